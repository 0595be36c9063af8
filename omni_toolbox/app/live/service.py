"""The shared cache and scheduler of the page's computations (:mod:`.engine`).

One :class:`Service` serves every browser tab of a server. Work runs in worker
processes (``spawn``; they ignore Ctrl-C and are stopped by :meth:`Service.close`):

* the **design lane**, one process per usable core: the designs and the simulations;
* the **slow lane**, one process: the searches (a refused design's fix command,
  ``--fastest``), the firmware figures and the saves that build C or run the whole
  pipeline, so that they never hold up a design.

Each lane runs the queued task of the best priority first: the current design (0), its
simulations and a requested search (1), its fix command (2), its firmware figures (3),
then the designs of the
slider positions around the current one (:meth:`Service.prefetch`, 10 and up by
distance), so that the next move of a slider finds its design computed. Results are
kept (at most :data:`KEEP`), keyed by their inputs: a position once computed answers at
once.
"""

from __future__ import annotations

import heapq
import itertools
import multiprocessing
import shutil
import sys
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from omni_toolbox.app.live.engine import cpu_count, worker_init

__all__ = ["KEEP", "Failed", "Service", "Task"]

KEEP = 4000
"""Results kept; a design's is a few kB."""


@dataclass(frozen=True)
class Failed:
    """A task that raised (a bug or a stopped worker): its one-line reason."""

    reason: str


@dataclass(frozen=True)
class Task:
    """A computation: ``function(*arguments)`` in ``lane``, cached under ``key``."""

    key: Hashable
    function: Callable[..., Any]
    arguments: tuple[Any, ...]
    lane: str = "design"


@dataclass(order=True)
class _Queued:
    priority: int
    order: int
    task: Task = field(compare=False)


_TRACKER_QUIET = "ignore::UserWarning:multiprocessing.resource_tracker"
"""Workers stopped at once leave their queues' semaphores to the resource tracker, which
removes them; its warning that it did is not for the user. The tracker process reads
its warning filters from ``sys.warnoptions``."""


class _Lane:
    def __init__(self, workers: int, scratch: Path) -> None:
        if _TRACKER_QUIET not in sys.warnoptions:
            sys.warnoptions.append(_TRACKER_QUIET)
        context = multiprocessing.get_context("spawn")
        self.workers = workers
        self.pool = ProcessPoolExecutor(
            workers, mp_context=context, initializer=worker_init, initargs=(str(scratch),)
        )
        self.queue: list[_Queued] = []
        self.running = 0


class Service:
    """Cache and scheduler of :mod:`.engine` tasks (module docstring)."""

    def __init__(self, workers: int | None = None) -> None:
        design_workers = max(1, cpu_count()) if workers is None else workers
        # The workers' temporary folder: removed whole by close(), whatever a worker
        # stopped mid-task left in it (a worker killed while a compiler ran, say).
        self._scratch = Path(tempfile.mkdtemp(prefix="omni-live-"))
        self._lanes = {
            "design": _Lane(design_workers, self._scratch),
            "slow": _Lane(1, self._scratch),
        }
        self._lock = threading.Lock()
        self._done: OrderedDict[Hashable, Any] = OrderedDict()
        self._priority: dict[Hashable, int] = {}
        self._running: set[Hashable] = set()
        self._callbacks: dict[Hashable, list[Callable[[Any], None]]] = {}
        self._order = itertools.count()
        self._closed = False

    # -- lookups ---------------------------------------------------------------------------

    def lookup(self, key: Hashable) -> Any | None:
        """The result of ``key`` if computed, else None."""
        with self._lock:
            if key in self._done:
                self._done.move_to_end(key)
                return self._done[key]
            return None

    def pending(self) -> int:
        """Tasks queued or running."""
        with self._lock:
            return sum(len(lane.queue) + lane.running for lane in self._lanes.values())

    # -- requests --------------------------------------------------------------------------

    def request(
        self, task: Task, *, priority: int, callback: Callable[[Any], None] | None = None
    ) -> Any | None:
        """The result if computed (``callback`` not called); else queue ``task`` and return None.

        ``callback(result)`` is then called once from a worker-result thread.
        """
        with self._lock:
            if task.key in self._done:
                self._done.move_to_end(task.key)
                return self._done[task.key]
            if callback is not None:
                self._callbacks.setdefault(task.key, []).append(callback)
            self._enqueue(task, priority)
            self._pump()
        return None

    def prefetch(self, tasks: Iterable[Task], *, base: int = 10) -> None:
        """Queue ``tasks`` (nearest first) at priorities ``base, base + 1, ...``.

        Queued prefetches that nobody waits for and that are not in ``tasks`` are
        dropped: the neighbourhood moved.
        """
        wanted = list(tasks)
        keys = {task.key for task in wanted}
        with self._lock:
            for lane in self._lanes.values():
                kept = [
                    item
                    for item in lane.queue
                    if item.priority < base
                    or item.task.key in keys
                    or item.task.key in self._callbacks
                ]
                for item in lane.queue:
                    if item not in kept:
                        self._priority.pop(item.task.key, None)
                lane.queue = kept
                heapq.heapify(lane.queue)
            for offset, task in enumerate(wanted):
                if task.key not in self._done:
                    self._enqueue(task, base + offset)
            self._pump()

    def _enqueue(self, task: Task, priority: int) -> None:
        if task.key in self._running:
            return
        known = self._priority.get(task.key)
        if known is not None and known <= priority:
            return
        lane = self._lanes[task.lane]
        if known is not None:  # raise its priority: drop the old entry
            lane.queue = [item for item in lane.queue if item.task.key != task.key]
            heapq.heapify(lane.queue)
        self._priority[task.key] = priority
        heapq.heappush(lane.queue, _Queued(priority, next(self._order), task))

    def _pump(self) -> None:
        if self._closed:
            return
        for lane in self._lanes.values():
            while lane.queue and lane.running < lane.workers:
                item = heapq.heappop(lane.queue)
                task = item.task
                self._priority.pop(task.key, None)
                if task.key in self._done or task.key in self._running:
                    continue
                try:
                    future = lane.pool.submit(task.function, *task.arguments)
                except (RuntimeError, BrokenProcessPool):
                    return
                lane.running += 1
                self._running.add(task.key)
                future.add_done_callback(partial(self._finished, task, lane))

    def _finished(self, task: Task, lane: _Lane, future: Future[Any]) -> None:
        try:
            result = future.result()
        except BaseException as error:  # a stopped pool, a bug: shown, never raised
            result = Failed(" ".join(str(error).split()) or type(error).__name__)
        with self._lock:
            lane.running -= 1
            self._running.discard(task.key)
            if not isinstance(result, Failed):
                self._done[task.key] = result
                while len(self._done) > KEEP:
                    self._done.popitem(last=False)
            callbacks = self._callbacks.pop(task.key, [])
            self._pump()
        for callback in callbacks:
            callback(result)

    # -- stopping --------------------------------------------------------------------------

    def close(self) -> None:
        """Drop the queues and stop the worker processes at once."""
        with self._lock:
            self._closed = True
            for lane in self._lanes.values():
                lane.queue.clear()
        processes = []
        managers = []
        for lane in self._lanes.values():
            processes += list(getattr(lane.pool, "_processes", {}).values())
            managers.append(getattr(lane.pool, "_executor_manager_thread", None))
            lane.pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        end = time.monotonic() + 0.5
        for process in processes:
            process.join(timeout=max(0.0, end - time.monotonic()))
            if process.is_alive():
                process.kill()
        end = time.monotonic() + 0.3  # their threads end once the processes are gone
        for thread in managers:
            if thread is not None:
                thread.join(timeout=max(0.0, end - time.monotonic()))
        shutil.rmtree(self._scratch, ignore_errors=True)
