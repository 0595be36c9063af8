"""``tune --fastest`` (design.search) and ``tune --scenario``: the fastest certified design.

Oracles: :func:`design.tune.tune` itself at the speeds the search reports (certified at
the result, refused 10 % above it), and the search's own record of every speed tried.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from design.search import RESOLUTION, fastest
from design.specs import PoleSpec, TransientSpec
from design.tune import NotCertifiedError, tune
from omni_toolbox.cli import cli
from omni_toolbox.exceptions import SpecError
from omni_toolbox.params import RobotParams
from omni_toolbox.uncertainty import UncertaintySpec


@pytest.mark.slow
def test_fastest_on_the_documented_box_certifies_and_ten_percent_more_is_refused() -> None:
    found = fastest(uncertainty=UncertaintySpec.default())
    omega = found.design.gains.spec["omega_n"]
    assert found.design.certified and omega >= 3.0
    above = found.refused_above.spec
    assert isinstance(above, PoleSpec)
    assert above.omega_n == pytest.approx(RESOLUTION * omega, rel=1e-12)
    assert not found.refused_above.certified
    with pytest.raises(NotCertifiedError, match="the drives saturate"):
        tune(spec=above)
    # Every speed the search says certifies does (tune agrees), and the result is the fastest.
    certified = [s.spec.omega_n for s in found.steps if s.certified]  # type: ignore[attr-defined]
    assert max(certified) == pytest.approx(omega)
    assert all(tune(spec=PoleSpec(omega_n=w, zeta=1.0)).certified for w in certified[:2])


def test_fastest_keeps_the_shape_parameter_and_refuses_what_it_cannot_search() -> None:
    with pytest.raises(SpecError, match="leave out --allow-saturation"):
        fastest(allow_saturation=True)
    # An exact, load-free box on a 48 V robot: the search brackets upwards.
    box = UncertaintySpec(
        mass=0, inertia=0, torque_constant=0, armature_resistance=0, wheel_radius=0,
        force=0, torque=0,
    )  # fmt: skip
    found = fastest(TransientSpec(settling_time=1.0, overshoot=5.0), uncertainty=box)
    spec = found.design.gains.spec
    assert spec["method"] == "transient" and spec["overshoot_percent"] == 5.0
    assert found.design.certified and not found.refused_above.certified


def _cli(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(cli, ["tune", *args])


@pytest.mark.slow
def test_the_cli_search_writes_what_it_found_and_prints_the_search(tmp_path: Path) -> None:
    out = tmp_path / "g.toml"
    result = _cli("--fastest", "--json", "--out", str(out))
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["certified"] is True and data["spec"]["omega_n"] >= 3.0
    assert data["search"][-1]["certified"] in (True, False)
    assert any(not step["certified"] for step in data["search"])
    text = _cli("--fastest").output
    assert "Search (--fastest):" in text and "refused (not certified: the drives saturate" in text


@pytest.mark.slow
def test_a_refusal_names_a_command_that_certifies(tmp_path: Path) -> None:
    # From the step start at omega_n 10 the shaped start certifies (same bandwidth). On a
    # robot with 12 V drives no shaped start fits, so the refusal names the --fastest
    # result. Each named command certifies, and no generic advice is printed.
    weak = tmp_path / "robot12.toml"
    dataclasses.replace(RobotParams.default(), voltage_limit=12.0).to_toml(weak)
    for given, changed in (
        (["--omega-n", "10"], lambda fix: ["--omega-n", "10", *fix]),
        (["--omega-n", "10", "--robot", str(weak)], lambda fix: [*fix, "--robot", str(weak)]),
    ):
        refused = _cli(*given)
        assert refused.exit_code == 2, given
        line = refused.output.strip().splitlines()[-1]
        assert line.startswith("error: ") and "the same command with " in line
        assert "lower the bandwidth" not in line
        fix = line.split("the same command with ")[1].split(" certifies")[0].split()
        assert fix[0] == ("--start" if "--robot" not in given else "--omega-n"), line
        assert _cli(*changed(fix)).exit_code == 0, fix


def test_fastest_refuses_a_given_speed() -> None:
    result = _cli("--fastest", "--omega-n", "4")
    assert result.exit_code == 2
    assert "--fastest searches --omega-n: leave it out" in result.output


def test_a_waypoint_scenario_is_designed_for(tmp_path: Path) -> None:
    path = tmp_path / "path.csv"
    path.write_text("t,x,y,theta\n0,0,0,0\n2,0.3,0.1,0.2\n4,0.3,0.4,0\n")
    result = _cli("--scenario", str(path), "--omega-n", "4", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["scenarios"] == ["path.csv"] and data["certified"] is True
    # It starts on its first waypoint: no initial error.
    assert data["initial_error"] == [0.0, 0.0, 0.0]
    assert math.isfinite(max(data["voltage_needed"]))


def test_an_unknown_scenario_is_one_line_naming_the_option(tmp_path: Path) -> None:
    result = _cli("--scenario", "spiral")
    assert result.exit_code == 2
    assert result.output.strip() == (
        "error: --scenario spiral: expected line, circle or a waypoints CSV file (t,x,y,theta)"
    )


def test_a_refusal_where_the_proof_cannot_apply_offers_no_bandwidth() -> None:
    """30 kHz over 4 s is past the proof's sample budget: no --omega-n can help."""
    with pytest.raises(NotCertifiedError) as info:
        tune(sample_time=1.0 / 30000.0, spec=PoleSpec(omega_n=4.0, zeta=1.0))
    assert info.value.proof is False
    assert "at most 100,000 samples" in str(info.value)
    assert str(info.value).endswith("--allow-saturation writes the design, not certified")
