"""Running a robustness campaign: the samples in chunks, the chunks on an executor.

The controller keeps the **nominal** robot; each plant is a sample
(:mod:`omni_toolbox.robustness.sampling`). The runs are simulated in chunks by
the compiled batch simulator (:func:`omni_toolbox.simulate.simulate_batch`);
the chunks are spread over a local process pool by default, or over any
:class:`concurrent.futures.Executor` a user passes, such as a
``dask.distributed`` client's ``get_executor()`` for campaigns that outgrow one
machine. The chunks are built as they are submitted, two per worker at a time,
and sized by :mod:`omni_toolbox.robustness.budget`, which also refuses a
campaign that would not fit in memory. Each chunk is reduced to its figures by
:func:`omni_toolbox.metrics.tracking_errors` where it ran, so only a few numbers
per sample travel back.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import multiprocessing.pool
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, as_completed, wait
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from omni_toolbox import controllers
from omni_toolbox.exceptions import ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotArrays, RobotParams
from omni_toolbox.robustness.budget import plan_campaign
from omni_toolbox.robustness.results import CampaignResult
from omni_toolbox.robustness.sampling import CampaignSamples
from omni_toolbox.scenarios import Scenario

__all__ = ["STEADY_WINDOW", "run_campaign"]

Array = npt.NDArray[np.float64]

STEADY_WINDOW = 1.0
"""The final window of the steady error, s."""
_POLL_SECONDS = 0.1
"""How often the parent looks at its pool: the latency of an interrupt."""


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
    peak_error: Array
    rms_error: Array
    s_ratio: Array
    steady_error: Array
    peak_voltage: Array
    steps: int


def _run_task(task: _Task) -> _Outcome:
    """Simulate one chunk; a module-level function, so a process pool can pickle it."""
    from omni_toolbox.disturbances import ConstantLoad
    from omni_toolbox.metrics import peak_after, peak_voltage, tracking_errors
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
    if not controllers.controller(task.controller).boundary_layer:
        s_ratio = np.full((count, 3), np.nan)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            s_ratio = np.max(np.abs(batch.s), axis=1) / phi
    return _Outcome(
        max_error=figures.max_error,
        peak_error=peak_after(batch.t, batch.error, transient_end(task.gains)),
        rms_error=figures.rms,
        s_ratio=s_ratio,
        steady_error=figures.steady_state_error,
        peak_voltage=peak_voltage(batch.voltage),
        steps=batch.steps * count,
    )


def transient_end(gains: Gains) -> tuple[float, float, float]:
    """Per axis, s: the PD design's 2 % settling time, where "after the transient" starts."""
    from omni_toolbox.metrics import pd_settling_time

    kp, kd = gains.column("kp"), gains.column("kd")
    ends = [pd_settling_time(p, d) for p, d in zip(kp, kd, strict=True)]
    return ends[0], ends[1], ends[2]


def _chunks(size: int, chunk: int) -> Iterator[slice]:
    for start in range(0, size, chunk):
        yield slice(start, min(start + chunk, size))


def _ignore_interrupts() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops them all (no traceback each).

    SIGTERM gets its default action back: a handler inherited from the parent
    would run only once the compiled loop returns, where the parent's
    ``terminate`` must end a worker at once.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run_in_pool(
    tasks: Iterator[tuple[int, _Task]], workers: int, done: Callable[[int, _Outcome], None]
) -> None:
    """The tasks on a pool of our own; on any exception or interrupt the workers are killed.

    At most two tasks per worker are queued at a time, so an interrupt waits for
    no queued work and the parent holds no more than that of the campaign.
    """
    pool = multiprocessing.get_context().Pool(processes=workers, initializer=_ignore_interrupts)
    try:
        pending: dict[int, multiprocessing.pool.AsyncResult[_Outcome]] = {}
        exhausted = False
        while pending or not exhausted:
            while not exhausted and len(pending) < 2 * workers:
                try:
                    index, task = next(tasks)
                except StopIteration:
                    exhausted = True
                    break
                pending[index] = pool.apply_async(_run_task, (task,))
            finished = [index for index, result in pending.items() if result.ready()]
            if not finished:
                # A short wait keeps Ctrl-C and SIGTERM prompt in the main thread.
                next(iter(pending.values())).wait(_POLL_SECONDS)
                continue
            for index in finished:
                done(index, pending.pop(index).get())
    except BaseException:
        pool.terminate()
        pool.join()
        raise
    pool.close()
    pool.join()


def _run_on_executor(
    tasks: Iterator[tuple[int, _Task]],
    executor: Executor,
    window: int,
    done: Callable[[int, _Outcome], None],
) -> None:
    """The tasks on the caller's executor, ``window`` at a time; queued ones cancelled on exit."""
    pending: dict[Future[_Outcome], int] = {}
    try:
        for index, task in tasks:
            pending[executor.submit(_run_task, task)] = index
            if len(pending) >= window:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    done(pending.pop(future), future.result())
        for future in as_completed(list(pending)):
            done(pending.pop(future), future.result())
    finally:
        for future in pending:
            future.cancel()


def run_campaign(
    samples: CampaignSamples,
    scenario: Scenario,
    *,
    robot: RobotParams,
    gains: Gains,
    controller: str = controllers.ISMC.name,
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
    controller : str
        A controller of :data:`omni_toolbox.controllers.CONTROLLERS`.
    duration : float, optional
        Simulated time, s (> 1, the steady window); default the scenario's.
    error_bound : 3 floats, optional
        The design's ultimate bound ``||h||_1 Phi`` per axis (m, m, rad), which
        the steady errors are judged against; without it they are reported
        but not judged (:class:`~omni_toolbox.robustness.CampaignResult`).
    workers : int, optional
        Processes of the default local pool; default every usable core, and
        never more than those nor than there are chunks
        (:func:`~omni_toolbox.robustness.budget.plan_campaign`). ``1`` runs in
        this process (no pool).
    executor : concurrent.futures.Executor, optional
        Run the chunks there instead (e.g. ``dask.distributed.Client(...).get_executor()``);
        the caller owns it. ``workers`` then sets how many chunks are queued at once
        (twice that many).
    progress : callable, optional
        Called with the number of samples each finished chunk held.

    Raises
    ------
    ParameterError
        A bad option (named).
    WorkLimitError
        If the campaign would not fit in memory (the message says how many samples would).

    Notes
    -----
    An interrupt (``KeyboardInterrupt``, or any exception in the caller's
    thread) stops the campaign at once: the pool's processes are killed, none is
    left behind, and nothing is returned.
    """
    controllers.controller(controller)  # one error naming the controllers there are
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ParameterError(f"workers must be a whole number >= 1, got {workers!r}")
    duration = scenario.duration if duration is None else float(duration)
    if not (math.isfinite(duration) and duration > STEADY_WINDOW):
        raise ParameterError(f"duration must be > 1 s (the steady window), got {duration!r}")
    if error_bound is not None:
        if len(error_bound) != 3 or not all(math.isfinite(b) and b >= 0 for b in error_bound):
            raise ParameterError(
                f"error_bound must be 3 finite numbers >= 0 (m, m, rad), got {error_bound!r}"
            )
        error_bound = (float(error_bound[0]), float(error_bound[1]), float(error_bound[2]))
    steps = round(duration / gains.sample_time) + 1
    plan = plan_campaign(samples.size, steps=steps, workers=workers)
    in_process = executor is None and plan.workers == 1

    def tasks() -> Iterator[tuple[int, _Task]]:
        # Built as they are submitted: the plants of one chunk at a time.
        for index, part in enumerate(_chunks(samples.size, plan.chunk)):
            yield (
                index,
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
                ),
            )

    outcomes: dict[int, _Outcome] = {}

    def done(index: int, outcome: _Outcome) -> None:
        outcomes[index] = outcome
        if progress:
            progress(outcome.max_error.shape[0])

    if in_process:
        for index, task in tasks():
            done(index, _run_task(task))
    else:
        first = next(tasks())[1]
        _warm_up(first)
        if executor is None:
            _run_in_pool(tasks(), plan.workers, done)
        else:
            _run_on_executor(tasks(), executor, 2 * (workers or plan.workers), done)
    ordered = [outcomes[i] for i in range(plan.chunks)]

    def stack(name: str) -> Array:
        return np.concatenate([getattr(o, name) for o in ordered], axis=0)

    return CampaignResult(
        samples=samples,
        controller=controller,
        max_error=stack("max_error"),
        peak_error=stack("peak_error"),
        transient_end=transient_end(gains),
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
