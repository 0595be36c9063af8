"""Running a robustness campaign: the samples in chunks, the chunks on an executor.

The controller keeps the **nominal** robot; each plant is a sample
(:mod:`omni_toolbox.robustness.sampling`). The runs are simulated in chunks by
the compiled batch simulator (:func:`omni_toolbox.simulate.simulate_batch`);
the chunks are spread over a :class:`concurrent.futures.Executor`: a local
process pool by default, or any executor a user passes, such as a
``dask.distributed`` client's ``get_executor()`` for campaigns that outgrow one
machine. Each chunk is reduced to its figures by
:func:`omni_toolbox.metrics.tracking_errors` where it ran, so only a few numbers
per sample travel back.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotArrays, RobotParams
from omni_toolbox.robustness.results import CampaignResult
from omni_toolbox.robustness.sampling import CampaignSamples
from omni_toolbox.scenarios import Scenario

__all__ = ["CHUNK", "STEADY_WINDOW", "run_campaign"]

Array = npt.NDArray[np.float64]

CHUNK = 100
"""Runs per task: about 50 MB of logged samples for a 4-s run at 1 kHz."""
STEADY_WINDOW = 1.0
"""The final window of the steady error, s."""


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
    from omni_toolbox.metrics import peak_voltage, tracking_errors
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
    figures = tracking_errors(batch.t, batch.error, steady_window=STEADY_WINDOW)
    count = batch.error.shape[0]
    phi = np.asarray(task.gains.column("phi"))
    if task.controller == "pid":
        s_ratio = np.full((count, 3), np.nan)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            s_ratio = np.max(np.abs(batch.s), axis=1) / phi
    return _Outcome(
        max_error=figures.max_error,
        rms_error=figures.rms,
        s_ratio=s_ratio,
        steady_error=figures.steady_state_error,
        peak_voltage=peak_voltage(batch.voltage),
        steps=batch.steps * count,
    )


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
    error_bound: tuple[float, float, float] | None = None,
    workers: int | None = None,
    executor: Executor | None = None,
    progress: Callable[[int], None] | None = None,
) -> CampaignResult:
    """Simulate every sample and collect the outcomes (module docstring).

    Parameters
    ----------
    samples : CampaignSamples
        From :func:`~omni_toolbox.robustness.sample_campaign`.
    scenario : Scenario
        Reference trajectory (and the duration, unless ``duration`` is given).
    robot : RobotParams
        The nominal robot the controller uses.
    gains : Gains
    controller : {"ismc", "pid", "smc"}
    duration : float, optional
        Simulated time, s (> 1, the steady window); default the scenario's.
    error_bound : 3 floats, optional
        The design's ultimate bound ``||h||_1 Phi`` per axis (m, m, rad), which
        the steady errors are judged against; without it they are reported
        but not judged (:class:`~omni_toolbox.robustness.CampaignResult`).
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
    if not (math.isfinite(duration) and duration > STEADY_WINDOW):
        raise ParameterError(f"duration must be > 1 s (the steady window), got {duration!r}")
    if error_bound is not None:
        if len(error_bound) != 3 or not all(math.isfinite(b) and b > 0 for b in error_bound):
            raise ParameterError(
                f"error_bound must be 3 finite numbers > 0 (m, m, rad), got {error_bound!r}"
            )
        error_bound = (float(error_bound[0]), float(error_bound[1]), float(error_bound[2]))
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
        for part in _chunks(samples.size, CHUNK)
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
        error_bound=error_bound,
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
