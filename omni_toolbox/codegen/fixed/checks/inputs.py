"""Random inputs of a fixed-point law's declared ranges, for its verification and accuracy.

:func:`operating_inputs` draws the operating range (:class:`~.ranges.OperatingRange`),
:func:`layer_inputs` normal tracking inside the boundary layer, :func:`parameter_rows`
parameter vectors of the box of an export with run-time parameters and
:func:`outside_rows` vectors one LSB outside it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from omni_toolbox.codegen.fixed.lowering.law import FixedLaw

__all__ = ["layer_inputs", "operating_inputs", "outside_rows", "parameter_rows"]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def operating_inputs(
    law: FixedLaw, gains_kd: tuple[float, ...], n: int, seed: int
) -> tuple[tuple[IntArray, IntArray, IntArray, IntArray], tuple[Array, Array, Array, Array]]:
    """``n`` random inputs strictly inside the box: integers and the SI values they encode.

    The error is drawn first, then the position uniformly where both it and the
    reference position ``pose + error`` are inside the pose range (the step refuses
    either outside). The SI heading reference is the pose heading plus the wrapped
    error, so the double law (which does not wrap) sees the same error.
    """
    box = law.box
    rng = np.random.default_rng(seed)

    def u(bound: object, shape: tuple[int, ...]) -> Array:
        return rng.uniform(-1.0, 1.0, shape) * np.asarray(bound) * 0.999

    error = u(box.error, (n, 3))
    reach = 0.999 * box.pose
    low = np.maximum(-reach, -reach - error[:, :2])
    high = np.minimum(reach, reach - error[:, :2])
    position = low + rng.uniform(0.0, 1.0, (n, 2)) * (high - low)
    pose = np.column_stack([position, rng.uniform(-np.pi, np.pi, n)])
    ref = np.column_stack([pose + error, u(box.velocity, (n, 3)), u(box.acceleration, (n, 3))])
    velocity = u(box.velocity, (n, 3))
    x = np.zeros((n, law.n_state))
    x[:, :3] = u(law.integral_bounds, (n, 3))
    if law.n_state > 3:
        x[:, 3:] = np.asarray(gains_kd) * u(box.error, (n, 3)) + u(
            2.0 * np.asarray(box.velocity), (n, 3)
        )
    ints = (
        law.to_int("x", x),
        law.to_int("pose", pose),
        law.to_int("velocity", velocity),
        law.to_int("ref", ref),
    )
    real = [law.from_int(a, v) for a, v in zip(("x", "pose", "velocity", "ref"), ints, strict=True)]
    wrapped = np.angle(np.exp(1j * (real[3][:, 2] - real[1][:, 2])))
    real[3][:, 2] = real[1][:, 2] + wrapped
    return ints, (real[0], real[1], real[2], real[3])


def parameter_rows(law: FixedLaw, n: int, seed: int) -> tuple[IntArray, Array]:
    """``n`` parameter vectors of the box that ``set_parameters`` accepts: integers, SI.

    Each run-time element is drawn log-uniformly in its range (0.1 % inside the ends);
    rows breaking ``T_s rho < Phi`` are drawn again.
    """
    from omni_toolbox.codegen.fixed.lowering.parameters import check_parameters

    box = law.parameters
    if box is None:
        raise ValueError("this fixed-point law has no run-time parameters")
    rng = np.random.default_rng(seed)
    rows: list[IntArray] = []
    count = 0
    while count < n:
        values = np.tile(np.asarray(box.values), (2 * n, 1))
        for i, (lo, hi) in box.runtime.items():
            low, high = np.log(lo) + 1e-3, np.log(hi) - 1e-3
            values[:, i] = (
                np.exp(rng.uniform(low, high, 2 * n)) if lo > 0 else rng.uniform(lo, hi, 2 * n)
            )
        p = box.to_int(values)
        p = p[check_parameters(law.kind, box, p)]
        rows.append(p)
        count += len(p)
    p = np.concatenate(rows)[:n]
    return p, box.to_si(p)


def outside_rows(law: FixedLaw) -> IntArray:
    """Parameter rows that ``set_parameters`` must refuse: each element one LSB outside
    one end of its range (the others at their design values)."""
    box = law.parameters
    if box is None:
        raise ValueError("this fixed-point law has no run-time parameters")
    design = box.to_int(np.asarray(box.values))[0]
    rows = []
    for i, (lo, hi) in box.limits().items():
        for value in (lo - 1, hi + 1):
            row = design.copy()
            row[i] = value
            rows.append(row)
    return np.asarray(rows, dtype=np.int64)


def layer_inputs(
    law: FixedLaw, gains_kd: tuple[float, ...], n: int, seed: int
) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """``n`` integer inputs of normal operation: small errors, the state of a reset there.

    Position errors of 0.1 % and velocity errors of 1 % of the box, so ``s`` is inside the
    boundary layer and (almost) no wheel clamps: the path a tracking step takes.
    """
    _, (_, pose, velocity, ref) = operating_inputs(law, gains_kd, n, seed)
    ref = np.column_stack(
        [
            pose + 1e-3 * (ref[:, :3] - pose),
            velocity + 1e-2 * (ref[:, 3:6] - velocity),
            1e-2 * ref[:, 6:],
        ]
    )
    p, v, r = law.to_int("pose", pose), law.to_int("velocity", velocity), law.to_int("ref", ref)
    _, x = law.evaluate_reset(p, v, r, np.zeros((n, law.n_state), dtype=np.int64))
    return x, p, v, r
