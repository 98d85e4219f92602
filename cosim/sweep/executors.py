"""Executors: where the runs of a sweep execute, and how a crash or a hang is contained.

* :class:`SerialExecutor` runs tasks one after the other in this process, for debugging and
  tests. A hang in Python code is interrupted by ``SIGALRM`` after the timeout; a crash of
  native code takes the process down (use the Dask executors for isolation).
* :class:`DaskExecutor` runs tasks on Dask workers: an embedded ``LocalCluster`` of worker
  processes (one thread each) under nannies, or the cluster of ``--scheduler ADDRESS``.
  Workers persist across runs, so the scientific stack is imported once per worker.

Isolation on Dask: each task announces its start (worker address and pid) through a Dask
event topic. When a worker process dies (segfault, abort), its nanny starts a new one and
the scheduler, told to allow no retries, fails the task with ``KilledWorker``; the driver
looks up the death message the nanny logged for that pid ("killed by signal 11") and records
the run as failed with it. A task that was only queued on the dead worker is resubmitted.
A run older than its timeout is cancelled and its worker restarted through the nanny.
"""

from __future__ import annotations

import logging
import os
import re
import signal
import threading
import time
import warnings
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import CosimError, ScenarioError
from .resolve import RunTask
from .task import RunOutcome, execute_task, failed

#: Event topic on which workers announce the start of a run.
START_TOPIC = "cosim-sweep-start"
#: How long a submitted task may wait for a free worker before its timeout counts anyway (s).
_START_GRACE_S = 60.0
#: Worker processes of an embedded cluster (each imports the whole stack: ~150 MB).
MAX_WORKERS = 64
#: Runs in flight per worker thread (running + queued on the worker).
_QUEUED_PER_WORKER = 2


class Executor:
    """Runs tasks and yields their outcomes in completion order."""

    #: Number of runs that execute at the same time.
    workers: int = 1

    def execute(self, tasks: list[RunTask]) -> Iterator[RunOutcome]:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        """Release workers and connections."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# -- serial -------------------------------------------------------------------------------------


class RunTimeout(BaseException):
    """Raised inside a serial run by the alarm (a BaseException: no run handler catches it)."""


@contextmanager
def _alarm(seconds: float):
    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach the main thread only: no timeout here
        return

    def ring(_signum, _frame):
        raise RunTimeout

    previous = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


class SerialExecutor(Executor):
    """Every run in this process, one at a time."""

    workers = 1

    def execute(self, tasks: list[RunTask]) -> Iterator[RunOutcome]:
        for task in tasks:
            started = time.time()
            try:
                with _alarm(task.timeout_s):
                    outcome = execute_task(task)
            except RunTimeout:
                outcome = failed(task, f"timeout after {task.timeout_s:g} s", started)
            yield outcome


# -- Dask ---------------------------------------------------------------------------------------

_DEATH = re.compile(r"Worker process (\d+) (was killed by signal (\d+)|exited with status (-?\d+)|was killed by unknown signal)")


class _DeathLog(logging.Handler):
    """Keeps the nanny's last messages about dead worker processes, by pid."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.reasons: dict[int, str] = {}

    def emit(self, record: logging.LogRecord) -> None:
        match = _DEATH.search(record.getMessage())
        if match:
            pid, _, sig, status = match.groups()
            reason = (f"worker died (signal {sig})" if sig else
                      f"worker died (exit status {status})" if status else "worker died (unknown signal)")
            self.reasons[int(pid)] = reason
            while len(self.reasons) > 1000:
                self.reasons.pop(next(iter(self.reasons)))


_death_log: _DeathLog | None = None


def _install_death_log(dask_server=None) -> bool:
    """Attach the death-message handler to this process's nanny logger (once)."""
    global _death_log
    if _death_log is None:
        _death_log = _DeathLog()
        logger = logging.getLogger("distributed.nanny")
        logger.addHandler(_death_log)
        if logger.getEffectiveLevel() > logging.INFO:
            logger.setLevel(logging.INFO)
    return True


def _death_reasons(dask_server=None) -> dict[int, str]:
    return dict(_death_log.reasons) if _death_log is not None else {}


def _allow_failures(count: int, dask_scheduler=None) -> int:
    """Set how often a task may lose its worker before it fails; returns the old count.

    Zero: a run that kills its worker fails at once instead of killing the next worker too.
    """
    old, dask_scheduler.allowed_failures = dask_scheduler.allowed_failures, count
    return old


#: What every run imports: loaded when a worker starts (about 2 s), not inside a run's timeout.
WARM_MODULES = ("cosim.run", "cosim.sweep.task", "fmpy", "pyarrow.parquet", "pandas")


def _warm_up_worker(dask_worker=None) -> None:
    import importlib

    for module in WARM_MODULES:
        importlib.import_module(module)


def _warm_up_plugin():
    """A worker plugin that imports :data:`WARM_MODULES` on every worker, restarted ones too."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class WarmUp(WorkerPlugin):
        name = "cosim-sweep-warm-up"
        idempotent = True

        def setup(self, worker) -> None:
            _warm_up_worker()

    return WarmUp()


def run_on_worker(task: RunTask) -> RunOutcome:
    """The Dask task: announce the start, then run."""
    from distributed import get_worker

    worker = get_worker()
    worker.log_event(START_TOPIC, {"key": task.key, "worker": worker.address, "pid": os.getpid()})
    return execute_task(task)


class DaskExecutor(Executor):
    """Runs on a Dask cluster: embedded (``scheduler=None``) or at ``scheduler``.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the embedded cluster (default: all cores). Ignored with
        ``scheduler``, whose workers are counted instead.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``).
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        import dask
        from distributed import Client, LocalCluster

        self._cluster = None
        # quieter worker processes: they read this when they import distributed
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            if scheduler is None:
                # the scheduler's HTTP endpoint moves to a free port when 8787 is taken: not news
                warnings.filterwarnings("ignore", message="Port 8787 is already in use", category=UserWarning)
                self._cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                             processes=True, dashboard_address=None,
                                             # the driver reports lost workers itself, as run failures
                                             silence_logs=logging.CRITICAL)
                self.client = Client(self._cluster)
            else:
                self.client = Client(scheduler)
        # a shared scheduler gets its own setting back on close
        self._allowed_failures = self.client.run_on_scheduler(_allow_failures, 0)
        _install_death_log()
        self.client.run(_install_death_log, nanny=True)
        self.client.register_plugin(_warm_up_plugin())
        self._started: dict[str, tuple[float, str, int]] = {}
        self._last_start: dict[int, str] = {}  # worker pid -> key of the last run it started
        self.client.subscribe_topic(START_TOPIC, self._on_start)

    def _on_start(self, event) -> None:
        _, message = event
        # the driver's clock, not the worker's: machines may disagree on the time
        self._started[message["key"]] = (time.time(), message["worker"], message["pid"])
        self._last_start[message["pid"]] = message["key"]

    @property
    def workers(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def close(self) -> None:
        try:
            self.client.unsubscribe_topic(START_TOPIC)
            if self._cluster is None:
                self.client.run_on_scheduler(_allow_failures, self._allowed_failures)
        except Exception:  # noqa: BLE001 - closing anyway
            pass
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def _death_reason(self, pid: int | None) -> str:
        deadline = time.time() + 15.0  # a busy machine: the nanny may log it seconds later
        while pid is not None and time.time() < deadline:
            # the nanny logs the exit a moment after the scheduler notices the lost worker
            reasons = {}
            try:
                for found in self.client.run(_death_reasons, nanny=True).values():
                    reasons.update(found)
            except Exception:  # noqa: BLE001 - a nanny may be restarting; the reason is best effort
                pass
            if pid in reasons:
                return reasons[pid]
            time.sleep(0.1)
        return "worker died"

    def _restart(self, worker: str | None) -> None:
        if worker is None:
            return
        try:
            self.client.restart_workers([worker], timeout=60, raise_for_error=False)
        except Exception:  # noqa: BLE001 - the worker may be gone already
            pass

    def execute(self, tasks: list[RunTask]) -> Iterator[RunOutcome]:
        from distributed import wait
        from distributed.scheduler import KilledWorker

        queue = deque(tasks)
        inflight: dict = {}  # future -> (task, submitted at)
        attempts: dict[str, int] = {}
        capacity, counted = self.workers, time.time()
        while queue or inflight:
            if time.time() - counted > 1.0:  # workers come and go (restarts, a growing cluster)
                capacity, counted = self.workers, time.time()
            # one run queued behind each running one: a worker never waits for the driver to
            # commit and resubmit. A queued run lost with its worker is resubmitted (no start seen).
            while queue and len(inflight) < _QUEUED_PER_WORKER * capacity:
                task = queue.popleft()
                attempts[task.key] = attempts.get(task.key, 0) + 1
                future = self.client.submit(run_on_worker, task, key=f"run-{task.key[:20]}-{attempts[task.key]}",
                                            pure=False)
                inflight[future] = (task, time.time())
            try:
                done, _ = wait(list(inflight), timeout=0.2, return_when="FIRST_COMPLETED")
            except TimeoutError:  # none finished in this interval
                done = set()
            for future in done:
                task, submitted = inflight.pop(future)
                started = self._started.pop(task.key, None)
                outcome, error = _settled(future)
                if outcome is not None:
                    yield outcome
                    continue
                if error is None or isinstance(error, KilledWorker):  # lost with its worker
                    last = getattr(error, "last_worker", None)
                    pid = started[2] if started else getattr(last, "pid", None)
                    # Only queued on the dead worker, or finished there before a later run killed
                    # it (its result was lost with the worker's memory): not the cause, run again.
                    innocent = started is None or self._last_start.get(pid, task.key) != task.key
                    if innocent and attempts[task.key] < 3:
                        queue.appendleft(task)
                        continue
                    yield failed(task, self._death_reason(pid), started[0] if started else submitted)
                else:
                    yield failed(task, f"{type(error).__name__}: {error}".splitlines()[0], submitted)
            now = time.time()
            for future, (task, submitted) in list(inflight.items()):
                started = self._started.get(task.key)
                if started is None and now - submitted > task.timeout_s + _START_GRACE_S:
                    # no start announced (lost event, or stuck before it): ask the scheduler
                    where = [w for w, keys in self.client.processing().items() if future.key in keys]
                    started = (submitted, where[0] if where else None, None)
                if started is None or now - started[0] <= task.timeout_s:
                    continue
                del inflight[future]
                self._started.pop(task.key, None)
                future.cancel()
                # a restart takes seconds (a new process imports the stack): do not stall the others
                threading.Thread(target=self._restart, args=(started[1],), daemon=True).start()
                yield failed(task, f"timeout after {task.timeout_s:g} s", started[0], task.timeout_s)


def check_executor(kind: str, workers: int | None = None, scheduler: str | None = None) -> None:
    """Refuse an executor that cannot be made, before a sweep writes anything (exit code 2)."""
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise ScenarioError("--workers", str(workers), f"expected 1 to {MAX_WORKERS} worker processes")
    if kind not in ("serial", "local", "dask"):
        raise ScenarioError("--executor", kind, "unknown executor (serial, local, dask)")
    if kind == "dask" and not scheduler:
        raise ScenarioError("--executor", kind, "the dask executor needs --scheduler ADDRESS")


def _settled(future) -> tuple[RunOutcome | None, BaseException | None]:
    """A done future's outcome, or its error (None when it was lost or cancelled with its worker).

    Two workers dying at once can leave a future whose status moves while it is read; any
    surprise here is taken as "lost", never raised into the sweep.
    """
    import asyncio

    try:
        if future.status == "finished":
            return future.result(), None
        if future.status == "error":
            return None, future.exception()
    except (Exception, asyncio.CancelledError) as exc:  # noqa: BLE001 - see above
        from distributed.scheduler import KilledWorker

        return None, exc if isinstance(exc, KilledWorker) else None
    return None, None


def make_executor(kind: str, workers: int | None = None, scheduler: str | None = None) -> Executor:
    """``serial``, ``local`` (embedded Dask cluster) or ``dask`` (needs ``scheduler``)."""
    check_executor(kind, workers, scheduler)
    if kind == "serial":
        return SerialExecutor()
    try:
        import distributed  # noqa: F401 - only to give a one-line hint when it is missing
    except ImportError:
        raise CosimError(f"the {kind} executor needs dask.distributed (pip install 'dask[distributed]'); "
                         "or use --executor serial") from None
    return DaskExecutor(workers=workers) if kind == "local" else DaskExecutor(scheduler=scheduler)
