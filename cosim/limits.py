"""Resource limits of a run and of a sweep, checked before anything is allocated.

Each limit is stated in ``docs/scenarios.md`` (and ``cosim/sweep/README.md``); a scenario
or sweep beyond one is refused with one line naming the key, in a fraction of a second.
"""

from __future__ import annotations

#: Base steps of one run (``duration_s / step_s``): a billion is days of stepping already.
MAX_STEPS = 10**9
#: Memory preallocated for one run: the recorded table and the link buffers (bytes).
MAX_BUFFER_BYTES = 2 * 1024**3
#: How far the step size handed out may differ from ``step_s`` anywhere on the time grid
#: (relative): beyond it the doubles near ``start_s`` or the end cannot carry the step.
GRID_TOLERANCE = 1e-6
#: Runs of one sweep (design points × group values × replicates).
MAX_RUNS = 100_000
#: Nesting of a YAML file (a scenario is a few levels deep; the parser recurses per level).
MAX_YAML_DEPTH = 100
#: Size of a scenario or sweep file.
MAX_YAML_BYTES = 16 * 1024**2
#: Nodes a YAML file may expand to through aliases (``*name`` repeats ``&name``'s nodes).
MAX_YAML_NODES = 1_000_000



#: Unpacked size of an FMU archive (all entries): beyond it the archive is refused, unopened.
MAX_FMU_UNPACKED_BYTES = 1024**3
#: Entries of an FMU archive.
MAX_FMU_ENTRIES = 10_000


def byte_size(count: float) -> str:
    """A byte count for a message: ``2.0 GiB``, ``14.6 TiB``."""
    for unit, size in (("TiB", 1024**4), ("GiB", 1024**3), ("MiB", 1024**2)):
        if count >= size:
            return f"{count / size:.1f} {unit}"
    return f"{count / 1024:.1f} KiB"
