"""Monte Carlo robustness campaign: sample the uncertainty box, simulate in batch, summarise.

Each sample draws, independently and uniformly:

* every uncertain robot parameter in ``nominal * [1 - err, 1 + err]`` (the box
  of :class:`design.uncertainty.UncertaintySpec`; the back-EMF constant moves
  with the torque constant, one physical constant in SI units);
* a constant world-frame load (eq. (1)): a planar force uniform over the disc
  ``|[F_x, F_y]| <= force`` and a moment uniform in ``[-torque, torque]``;
* an initial pose: the scenario's, offset uniformly by up to
  :data:`DEFAULT_POSE_SPREAD` (2 cm, 2 cm, 2 deg); the robot starts at rest.

The controller keeps the **nominal** robot; each plant is a sample. The runs
are simulated in chunks by the compiled batch simulator
(:func:`omni_toolbox.simulate.simulate_batch`), the chunks are spread over a
:class:`concurrent.futures.Executor`: a local process pool by default, or any
executor a user passes, such as a ``dask.distributed`` client's
``get_executor()`` for campaigns that outgrow one machine.

Per sample it records the max and RMS tracking error per axis, the peak of
``|s| / Phi`` (the design's guarantee is ``<= 1``), the steady error over the
last second and the peak voltage. A sample **meets the designed bound** when
``|s| <= Phi`` on every axis for the whole run *and* its steady error is within
the design's ultimate bound ``||h||_1 Phi`` (:func:`design.bounds.error_gains`).
The guarantee holds for ideal sensing without voltage saturation; a sample
that saturates (the paper's initial errors saturate the default robot's
drives for a few tens of ms) can leave the layer, and the campaign shows how often.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Final

import numpy as np
import numpy.typing as npt

from omni_toolbox.conventions import AXES
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotArrays, RobotParams, stack_params
from omni_toolbox.scenarios import Scenario

if TYPE_CHECKING:
    from design.uncertainty import UncertaintySpec

__all__ = [
    "DEFAULT_POSE_SPREAD",
    "CampaignResult",
    "CampaignSamples",
    "run_campaign",
    "sample_campaign",
]

Array = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]

DEFAULT_POSE_SPREAD: Final = (0.02, 0.02, math.radians(2.0))
"""Largest offset of the initial pose from the scenario's, per axis (m, m, rad)."""

_SAMPLED = ("mass", "inertia", "torque_constant", "armature_resistance", "wheel_radius")
_CHUNK = 100  # runs per task: ~50 MB of logged samples for a 4-s run at 1 kHz


@dataclass(frozen=True)
class CampaignSamples:
    """The sampled plants, loads and initial poses; every array has a leading axis ``B``."""

    factors: dict[str, Array]
    """Per uncertain parameter, true / nominal, shape (B,)."""
    loads: Array
    """Constant world load ``[F_x, F_y, M]``, N, N, N m, shape (B, 3)."""
    initial_poses: Array
    """Shape (B, 3), m, m, rad."""

    @property
    def size(self) -> int:
        """Number of samples ``B``."""
        return int(self.initial_poses.shape[0])

    def plants(self, robot: RobotParams, indices: slice | Array = slice(None)) -> RobotArrays:
        """The true robots of the selected samples, as a :class:`RobotArrays` batch."""
        count = self.initial_poses[indices].shape[0]
        base = stack_params([robot])
        columns = {f.name: np.repeat(getattr(base, f.name), count, axis=0) for f in fields(base)}
        for name, factor in self.factors.items():
            columns[name] = columns[name] * factor[indices]
        # K_t and K_b are one physical constant in SI units: they move together.
        columns["back_emf_constant"] = (
            columns["back_emf_constant"] * self.factors["torque_constant"][indices]
        )
        return RobotArrays(**columns)


def sample_campaign(
    uncertainty: UncertaintySpec,
    scenario: Scenario,
    *,
    samples: int,
    seed: int = 0,
    pose_spread: tuple[float, float, float] = DEFAULT_POSE_SPREAD,
) -> CampaignSamples:
    """Draw ``samples`` plants, loads and initial poses (module docstring), reproducibly."""
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ParameterError(f"samples must be a whole number >= 1, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    factors = {
        name: 1.0 + getattr(uncertainty, name) * rng.uniform(-1.0, 1.0, samples)
        for name in _SAMPLED
    }
    radius = uncertainty.force * np.sqrt(rng.uniform(0.0, 1.0, samples))
    angle = rng.uniform(-math.pi, math.pi, samples)
    moment = uncertainty.torque * rng.uniform(-1.0, 1.0, samples)
    loads = np.stack([radius * np.cos(angle), radius * np.sin(angle), moment], axis=1)
    offsets = rng.uniform(-1.0, 1.0, (samples, 3)) * np.asarray(pose_spread)
    return CampaignSamples(
        factors=factors, loads=loads, initial_poses=np.asarray(scenario.initial_pose) + offsets
    )


@dataclass(frozen=True)
class CampaignResult:
    """Per-sample outcomes of a campaign (arrays with a leading axis ``B``)."""

    samples: CampaignSamples
    controller: str
    max_error: Array
    """``max_t |e|`` per axis, shape (B, 3), m, m, rad."""
    rms_error: Array
    """RMS of ``e`` per axis, shape (B, 3)."""
    s_ratio: Array
    """``max_t |s| / Phi`` per axis, shape (B, 3) (ISMC and SMC; NaN for PID)."""
    steady_error: Array
    """``max |e|`` over the last second, per axis, shape (B, 3)."""
    peak_voltage: Array
    """``max |u_i|``, shape (B,), V."""
    error_bound: tuple[float, float, float]
    """The design's ultimate bound ``||h||_1 Phi`` per axis, m, m, rad."""
    controller_steps: int
    """Controller steps simulated in all."""

    @property
    def certified(self) -> bool:
        """Whether the designed bound applies: it is the ISMC's (``s(0) = 0``, eq. (49)).

        A PID has no ``s``; the classical SMC's ``s`` starts away from 0 (reaching phase).
        """
        return self.controller == "ismc"

    @property
    def met_layer(self) -> Mask:
        """Per sample: ``|s| <= Phi`` on every axis for the whole run, shape (B,)."""
        return np.all(self.s_ratio <= 1.0, axis=1)

    @property
    def met_error_bound(self) -> Mask:
        """Per sample: steady error within the design's bound on every axis, shape (B,)."""
        return np.all(self.steady_error <= np.asarray(self.error_bound), axis=1)

    @property
    def met_bound(self) -> Mask:
        """Per sample: both of the above, shape (B,)."""
        return self.met_layer & self.met_error_bound

    @property
    def worst_index(self) -> int:
        """The sample with the largest steady error relative to the bound."""
        relative = self.steady_error / np.asarray(self.error_bound)
        return int(np.argmax(np.max(relative, axis=1)))

    def worst_case(self) -> dict[str, float]:
        """Parameters and outcome of :attr:`worst_index`, for the report."""
        k = self.worst_index
        case = {f"{name}_factor": float(v[k]) for name, v in self.samples.factors.items()}
        case.update(dict(zip(("F_x", "F_y", "M"), map(float, self.samples.loads[k]), strict=True)))
        case.update(
            {f"{a}_0": float(v) for a, v in zip(AXES, self.samples.initial_poses[k], strict=True)}
        )
        case.update(
            {f"steady_e_{a}": float(v) for a, v in zip(AXES, self.steady_error[k], strict=True)}
        )
        case.update(
            {f"max_s_over_phi_{a}": float(v) for a, v in zip(AXES, self.s_ratio[k], strict=True)}
        )
        return case


@dataclass(frozen=True)
class _Task:
    """One chunk of a campaign: everything a worker process needs, picklable."""

    controller: str
    scenario: Scenario
    robot: RobotParams
    gains: Gains
    plants: RobotArrays
    loads: Array
    initial_poses: Array
    duration: float
    threads: int | None


@dataclass(frozen=True)
class _Outcome:
    max_error: Array
    rms_error: Array
    s_ratio: Array
    steady_error: Array
    peak_voltage: Array
    steps: int


def _run_task(task: _Task) -> _Outcome:
    """Simulate one chunk; a module-level function, so a process pool can pickle it."""
    from omni_toolbox.disturbances import ConstantLoad
    from omni_toolbox.simulate import simulate_batch

    loads = [[ConstantLoad(fx=f[0], fy=f[1], m=f[2])] for f in task.loads]
    batch = simulate_batch(
        task.controller,  # type: ignore[arg-type]
        task.scenario.trajectory,
        task.initial_poses,
        robot=task.robot,
        plant_robot=task.plants,
        gains=task.gains,
        disturbances=loads,
        duration=task.duration,
        threads=task.threads,
    )
    error = np.abs(batch.error)
    window = batch.t >= batch.t[-1] - 1.0
    phi = np.asarray(task.gains.column("phi"))
    if task.controller == "pid":
        s_ratio = np.full((error.shape[0], 3), np.nan)
    else:
        with np.errstate(divide="ignore"):
            s_ratio = np.max(np.abs(batch.s), axis=1) / phi
    return _Outcome(
        max_error=np.max(error, axis=1),
        rms_error=np.sqrt(np.mean(batch.error**2, axis=1)),
        s_ratio=s_ratio,
        steady_error=np.max(error[:, window], axis=1),
        peak_voltage=np.max(np.abs(batch.voltage), axis=(1, 2)),
        steps=batch.steps * error.shape[0],
    )


def _error_bound(gains: Gains) -> tuple[float, float, float]:
    from design.bounds import error_gains

    bound = [error_gains(a.kp, a.kd)[0] * a.phi for a in gains.axes]
    return bound[0], bound[1], bound[2]


def _chunks(size: int, chunk: int) -> Iterator[slice]:
    for start in range(0, size, chunk):
        yield slice(start, min(start + chunk, size))


def run_campaign(
    samples: CampaignSamples,
    scenario: Scenario,
    *,
    robot: RobotParams,
    gains: Gains,
    controller: str = "ismc",
    duration: float | None = None,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> CampaignResult:
    """Simulate every sample and collect the outcomes (module docstring).

    Parameters
    ----------
    samples : CampaignSamples
        From :func:`sample_campaign`.
    scenario : Scenario
        Reference trajectory (and the duration, unless ``duration`` is given).
    robot : RobotParams
        The nominal robot the controller uses.
    gains : Gains
    controller : {"ismc", "pid", "smc"}
    workers : int, optional
        Processes of the default local pool; default ``os.cpu_count()``.
        ``1`` runs in this process (no pool).
    executor : concurrent.futures.Executor, optional
        Run the chunks there instead (e.g. ``dask.distributed.Client(...).get_executor()``);
        the caller owns it. ``workers`` is then ignored.
    progress : callable, optional
        Called with the number of samples each finished chunk held.
    """
    if controller not in ("ismc", "pid", "smc"):
        raise ParameterError(f"controller must be one of ismc, pid, smc, got {controller!r}")
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise ParameterError(f"workers must be a whole number >= 1, got {workers!r}")
    duration = scenario.duration if duration is None else float(duration)
    if not (math.isfinite(duration) and duration > 1.0):
        raise ParameterError(f"duration must be > 1 s (the steady window), got {duration!r}")
    pool_size = workers or os.cpu_count() or 1
    in_process = executor is None and pool_size == 1
    tasks = [
        _Task(
            controller=controller,
            scenario=scenario,
            robot=robot,
            gains=gains,
            plants=samples.plants(robot, part),
            loads=samples.loads[part],
            initial_poses=samples.initial_poses[part],
            duration=duration,
            # In a pool each process takes one core; alone, the batch uses them all.
            threads=None if in_process else 1,
        )
        for part in _chunks(samples.size, _CHUNK)
    ]
    outcomes: dict[int, _Outcome] = {}
    if in_process:
        for index, task in enumerate(tasks):
            outcomes[index] = _run_task(task)
            if progress:
                progress(task.initial_poses.shape[0])
    else:
        _warm_up(tasks[0])
        own = executor is None
        pool = ProcessPoolExecutor(max_workers=pool_size) if own else executor
        assert pool is not None
        try:
            futures = {pool.submit(_run_task, task): i for i, task in enumerate(tasks)}
            for future in as_completed(futures):
                outcomes[futures[future]] = future.result()
                if progress:
                    progress(tasks[futures[future]].initial_poses.shape[0])
        finally:
            if own:
                pool.shutdown()
    ordered = [outcomes[i] for i in range(len(tasks))]

    def stack(name: str) -> Array:
        return np.concatenate([getattr(o, name) for o in ordered], axis=0)

    return CampaignResult(
        samples=samples,
        controller=controller,
        max_error=stack("max_error"),
        rms_error=stack("rms_error"),
        s_ratio=stack("s_ratio"),
        steady_error=stack("steady_error"),
        peak_voltage=stack("peak_voltage"),
        error_bound=_error_bound(gains),
        controller_steps=sum(o.steps for o in ordered),
    )


def _warm_up(task: _Task) -> None:
    """Compile the simulator once here, so pool workers load it from the disk cache."""
    one = slice(0, 1)
    plants = task.plants
    single = dataclasses.replace(
        task,
        plants=dataclasses.replace(
            plants, **{f.name: getattr(plants, f.name)[one] for f in fields(plants)}
        ),
        loads=task.loads[one],
        initial_poses=task.initial_poses[one],
        duration=0.01,
        threads=1,
    )
    _run_task(single)


def summary(result: CampaignResult) -> dict[str, object]:
    """Distributions (median, 95th percentile, max) and pass fractions, JSON-ready."""

    def spread(values: Array) -> dict[str, list[float]]:
        return {
            "median": np.nanmedian(values, axis=0).tolist(),
            "p95": np.nanpercentile(values, 95, axis=0).tolist(),
            "max": np.nanmax(values, axis=0).tolist(),
        }

    return {
        "controller": result.controller,
        "samples": result.samples.size,
        "max_error": spread(result.max_error),
        "rms_error": spread(result.rms_error),
        "s_over_phi": spread(result.s_ratio) if result.controller != "pid" else None,
        "steady_error": spread(result.steady_error),
        "error_bound": list(result.error_bound),
        # The designed bound is the ISMC's; for PID and SMC the fractions mean nothing.
        "fraction_met_layer": float(np.mean(result.met_layer)) if result.certified else None,
        "fraction_met_error_bound": (
            float(np.mean(result.met_error_bound)) if result.certified else None
        ),
        "fraction_met_bound": float(np.mean(result.met_bound)) if result.certified else None,
        "worst_case": result.worst_case(),
    }


def summary_table(result: CampaignResult) -> str:
    """A plain-text report of :func:`summary`."""
    info = summary(result)
    units = ("m", "m", "rad")
    lines = [
        f"{result.controller.upper()}: {result.samples.size} samples",
        f"{'quantity':<28} {'axis':<6} {'median':>11} {'p95':>11} {'max':>11}",
    ]
    rows = [
        ("max |e|", "max_error"),
        ("rms e", "rms_error"),
        ("steady |e| (last 1 s)", "steady_error"),
    ]
    if info["s_over_phi"] is not None:
        rows.append(("max |s|/Phi", "s_over_phi"))
    for label, key in rows:
        table = info[key]
        assert isinstance(table, dict)
        for i, axis in enumerate(AXES):
            unit = "" if key == "s_over_phi" else f" [{units[i]}]"
            lines.append(
                f"{label + unit:<28} {axis:<6} {table['median'][i]:>11.3g} "
                f"{table['p95'][i]:>11.3g} {table['max'][i]:>11.3g}"
            )
    bound = ", ".join(f"{b:.3g}" for b in result.error_bound)
    lines.append(f"designed error bound ||h||_1 Phi (x, y, theta): {bound}")
    if result.certified:
        lines += [
            f"met |s| <= Phi throughout:        {100 * np.mean(result.met_layer):.1f} %",
            f"met the steady error bound:       {100 * np.mean(result.met_error_bound):.1f} %",
            f"met both (the designed bound):    {100 * np.mean(result.met_bound):.1f} %",
        ]
    else:
        lines.append("met the designed bound:           n/a (the bound is the ISMC's)")
    lines.append("worst case (largest steady error / bound):")
    lines += [f"  {k} = {v:.6g}" for k, v in result.worst_case().items()]
    return "\n".join(lines)


def plot_histograms(result: CampaignResult, path: str | os.PathLike[str]) -> None:
    """Histograms of max |e|, steady |e| and max |s|/Phi per axis, written as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    quantities = [("max |e|", result.max_error), ("steady |e| (last 1 s)", result.steady_error)]
    if result.controller != "pid":
        quantities.append(("max |s| / Phi", result.s_ratio))
    figure, grid = plt.subplots(len(quantities), 3, figsize=(11, 2.8 * len(quantities)))
    units = ("m", "m", "rad")
    for row, (label, values) in enumerate(quantities):
        for col, axis in enumerate(AXES):
            ax = grid[row, col]
            ax.hist(values[:, col], bins=30, color="tab:blue", alpha=0.8)
            unit = "" if "Phi" in label else f" [{units[col]}]"
            ax.set_xlabel(f"{label}, {axis}{unit}")
            if "Phi" in label:
                ax.axvline(1.0, color="tab:red", linestyle="--", label="|s| = Phi")
            elif "steady" in label:
                ax.axvline(result.error_bound[col], color="tab:red", linestyle="--", label="bound")
            if col == 0:
                ax.set_ylabel("samples")
    verdict = (
        f": {100 * float(np.mean(result.met_bound)):.1f} % met the designed bound"
        if result.certified
        else ""
    )
    figure.suptitle(
        f"{result.controller.upper()} robustness, {result.samples.size} samples{verdict}"
    )
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
