"""Live progress of a sweep: a rich bar with done and failed counts and the ETA."""

from __future__ import annotations

from .task import RunOutcome


class SweepProgress:
    """A progress bar fed by :func:`cosim.sweep.run_sweep`; ``quiet`` shows nothing.

    Use as a context manager around the sweep.
    """

    def __init__(self, title: str, quiet: bool = False, console=None):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self._bar = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("[green]{task.fields[complete]} ok[/] [red]{task.fields[failed]} failed[/]"),
            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
            console=console, disable=quiet, transient=False,
        )
        self._title = title
        self._task = None
        self.complete = 0
        self.failed = 0

    def __enter__(self) -> SweepProgress:
        self._bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._bar.__exit__(*exc)

    def start(self, total: int, complete: int, failed: int) -> None:
        """``total`` runs, of which ``complete`` + ``failed`` were already in the store."""
        self.complete, self.failed = complete, failed
        # the ETA is estimated from the runs done now, so resumed runs do not count as progress
        self._task = self._bar.add_task(self._title, total=total - complete - failed,
                                        complete=complete, failed=failed)

    def advance(self, outcome: RunOutcome) -> None:
        """One run finished."""
        if outcome.status == "complete":
            self.complete += 1
        else:
            self.failed += 1
        self._bar.update(self._task, advance=1, complete=self.complete, failed=self.failed)
