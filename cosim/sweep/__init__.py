"""Robustness sweeps: many runs of one scenario over a design of overridden keys.

A sweep file names a base scenario and axes over any of its keys (:mod:`.spec`); the design
(:mod:`.design`) turns them into runs, each keyed by a hash of its resolved scenario and
component files (:mod:`.resolve`). Runs execute serially, on a local Dask cluster or on a
remote Dask scheduler (:mod:`.executors`), each in isolation (:mod:`.task`), and are committed
one by one to a resumable store (:mod:`.store`). Maps and a linear prediction are drawn
from the store (:mod:`.maps`, :mod:`.prediction`).

Nothing here knows what the scenario simulates.
"""

from .driver import run_sweep
from .spec import SweepSpec, load_sweep

__all__ = ["SweepSpec", "load_sweep", "run_sweep"]
