"""The design report's arithmetic: the share of ISMC's advantage due to its equivalent gains."""

from __future__ import annotations

import pytest

from omni_toolbox.app.report import advantage_from_gains


def test_share_when_equivalent_pid_matches_ismc() -> None:
    values = {"pid": (2.0, 1.0, 4.0), "ismc": (1.0, 0.5, 2.0), "pid_equivalent": (1.0, 0.75, 3.0)}
    assert advantage_from_gains(values, 0) == pytest.approx(1.0)
    assert advantage_from_gains(values, 1) == pytest.approx(0.5)
    assert advantage_from_gains(values, 2) == pytest.approx(0.5)


def test_share_above_one_when_equivalent_pid_beats_ismc() -> None:
    values = {"pid": (2.0,), "ismc": (1.0,), "pid_equivalent": (0.5,)}
    assert advantage_from_gains(values, 0) == pytest.approx(1.5)


def test_no_share_when_ismc_is_not_better() -> None:
    values = {"pid": (1.0,), "ismc": (1.2,), "pid_equivalent": (0.5,)}
    assert advantage_from_gains(values, 0) is None
    assert (
        advantage_from_gains({"pid": (1.0,), "ismc": (1.0,), "pid_equivalent": (0.0,)}, 0) is None
    )


def test_no_share_for_runs_that_never_settle_or_tiny_gains() -> None:
    inf = float("inf")
    assert (
        advantage_from_gains({"pid": (inf,), "ismc": (0.5,), "pid_equivalent": (0.4,)}, 0) is None
    )
    # A 2 % improvement is below the materiality threshold (5 %).
    assert (
        advantage_from_gains({"pid": (1.0,), "ismc": (0.98,), "pid_equivalent": (0.5,)}, 0) is None
    )
    # Both at the integration floor: no share.
    tiny = {"pid": (4e-12,), "ismc": (7e-14,), "pid_equivalent": (1e-13,)}
    assert advantage_from_gains(tiny, 0) is None
