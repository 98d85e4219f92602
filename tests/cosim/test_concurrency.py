"""Several processes sharing one cache at once: every build happens once, every run succeeds.

Four processes start together on an empty cache (as a sweep's workers, a ``cosim run`` and a
test session do on one machine), each building the demo FMUs and running the demo servo. The
first builds each FMU and the kernel while the others wait on the cache's lock, then take
the finished files; nobody sees a half-written one, and no temporary file is left.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo_servo.yaml"

WORKER = """
import json, sys, time
from pathlib import Path
go = Path(sys.argv[1])
import cosim
from cosim.fmus import builder
while not go.exists():
    time.sleep(0.01)
result = cosim.run(sys.argv[2], overrides={"duration_s": 0.2, "components.plant.options.mass_kg": 1.7})
print(json.dumps({"status": result.info["status"], "compilations": builder.compilation_count(),
                  "plant": result.info["components"]["plant"]["fmu"], "rows": len(result.frame)}))
"""


def test_processes_sharing_an_empty_cache_build_once_and_all_run(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "STS_COSIM_FMU_DIR": str(cache), "STS_COSIM_LIB_DIR": str(tmp_path / "lib")}
    go = tmp_path / "go"
    workers = [subprocess.Popen([sys.executable, "-c", WORKER, str(go), str(DEMO)], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
    time.sleep(3.0)  # all of them imported and waiting
    go.touch()
    outputs = []
    for worker in workers:
        out, err = worker.communicate(timeout=600)
        assert worker.returncode == 0, err
        outputs.append(json.loads(out.strip().splitlines()[-1]))
    assert all(o["status"] == "complete" and o["rows"] == 101 for o in outputs)
    assert len({o["plant"] for o in outputs}) == 1
    # the plant and the controller: built once in all, not once per process
    assert sum(o["compilations"] for o in outputs) == 2
    libraries = tmp_path / "lib"
    assert len(list(cache.glob("demo_plant-*.fmu"))) == 1 and len(list(libraries.glob("cosim-kernel-*.so"))) == 1
    leftovers = [p.name for folder in (cache, libraries) for p in folder.iterdir()
                 if p.name.startswith(".") and p.name != ".locks"]
    assert leftovers == [], leftovers


def test_the_tests_write_into_no_cache_of_the_user():
    """FMUs, compiled libraries and the kernel of a test session go to its own folders."""
    from cosim.kernel import library_path

    user = (Path.home() / ".cache" / "sts-cosim").resolve()
    for variable in ("STS_COSIM_FMU_DIR", "STS_COSIM_LIB_DIR"):
        assert variable in os.environ, f"{variable} is not isolated by tests/conftest.py"
        assert not Path(os.environ[variable]).resolve().is_relative_to(user)
    assert not library_path().resolve().is_relative_to(user)
