"""Running a sweep: plan, key, skip what the store has, execute the rest, commit each run."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError
from ..outdir import check_out
from ..supervise import sweep_stale_roots
from .design import plan_runs
from .executors import check_executor, make_executor
from .resolve import make_tasks
from .spec import load_sweep
from .store import Store, is_store


@dataclass
class SweepReport:
    """What a sweep did.

    Attributes
    ----------
    folder : Path
        The sweep store.
    planned : int
        Runs in the plan (rows of the table).
    distinct : int
        Distinct run keys.
    reused : int
        Keys already in the store (not run again).
    complete, failed : int
        Outcomes of the runs executed now.
    wall_s : float
        Wall time of the execution phase (s).
    workers : int
        Runs that executed at the same time.
    """

    folder: Path
    planned: int
    distinct: int
    reused: int
    complete: int
    failed: int
    wall_s: float
    workers: int


def default_out(spec, sweep_file: Path) -> Path:
    """``results/sweeps/<name>`` (the sweep's name, or its file's stem)."""
    return Path("results") / "sweeps" / (spec.name or Path(sweep_file).stem)


def run_sweep(sweep_file: str | Path, out: str | Path | None = None, executor: str = "local",
              workers: int | None = None, scheduler: str | None = None, resume: bool = False,
              progress=None) -> SweepReport:
    """Run (or resume) the sweep described by ``sweep_file`` into the store ``out``.

    Parameters
    ----------
    executor : str
        ``serial``, ``local`` (embedded Dask cluster of ``workers`` processes) or ``dask``
        (the cluster of ``scheduler``).
    resume : bool
        Continue the sweep already in ``out``; without it an existing store is refused.
    progress : SweepProgress, optional
        Receives ``start(total, complete, failed)`` and ``advance(outcome)``.

    Raises
    ------
    ScenarioError
        For a bad sweep file (exit code 2), or an existing store without ``resume``.
    """
    sweep_file = Path(sweep_file)
    check_executor(executor, workers, scheduler)
    if out is not None:
        out = check_out(out, accept=is_store, what="a sweep store")
    spec, base, base_file = load_sweep(sweep_file)
    if out is None:
        out = check_out(default_out(spec, sweep_file), accept=is_store, what="a sweep store")
    if is_store(out) and not resume:
        raise ScenarioError(str(out), "", "already holds a sweep: pass --resume to continue it, or another --out")
    plans = plan_runs(spec)
    keys, tasks = make_tasks(spec, base, base_file, plans)
    by_key = {task.key: task for task in tasks}
    with Store(out) as store:
        store.set_meta(sweep=spec.model_dump(mode="json"), sweep_file=str(sweep_file.resolve()),
                       base_file=str(base_file), axes=list(spec.all_axes()), metrics=list(spec.metrics),
                       facet=spec.facet)
        store.write_plan((plan.index, key, plan.replicate, plan.seed, plan.point, by_key[key].scenario)
                         for plan, key in zip(plans, keys))
        runs = store.runs()
        already = set(runs["key"])
        todo = [task for task in tasks if task.key not in already]
        done_before = runs[runs["key"].isin(by_key)]
        if progress is not None:
            progress.start(len(tasks), int((done_before["status"] == "complete").sum()),
                           int((done_before["status"] != "complete").sum()))
        complete = failed = 0
        started = time.perf_counter()
        active_workers = 0
        if todo:
            with make_executor(executor, workers, scheduler) as runner:
                active_workers = runner.workers
                for outcome in runner.execute(todo):
                    store.commit(outcome)
                    complete += outcome.status == "complete"
                    failed += outcome.status != "complete"
                    if progress is not None:
                        progress.advance(outcome)
        wall_s = time.perf_counter() - started
        store.write_table()
    sweep_stale_roots()  # of workers that died (their runs' temporary folders)
    return SweepReport(folder=out, planned=len(plans), distinct=len(tasks), reused=len(tasks) - len(todo),
                       complete=complete, failed=failed, wall_s=wall_s, workers=active_workers)
