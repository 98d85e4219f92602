"""Sweep keys follow everything that defines a run, native components' whole package included."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Prints the sweep key of every run of the sit-to-stand sweep, computed from the package copy
# found first on the path (no run is executed: keys come from the resolved scenario and the
# component fingerprints alone).
KEYS_SCRIPT = """
import sys
from pathlib import Path
import components, cosim
assert Path(components.__file__).resolve().is_relative_to(Path(sys.argv[1]).resolve()), components.__file__
from cosim.sweep.design import plan_runs
from cosim.sweep.resolve import Fingerprints
from cosim.sweep.spec import load_sweep
spec, base, base_file = load_sweep(sys.argv[2])
prints = Fingerprints(base_file.parent, str(base_file))
print(prints.of("body", base["components"]["body"]))
"""


def _body_fingerprint(root: Path, sweep: Path) -> str:
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run([sys.executable, "-c", KEYS_SCRIPT, str(root), str(sweep)], env=env, cwd=root,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_editing_a_body_module_changes_the_native_fingerprint(tmp_path):
    copy = tmp_path / "project"
    for part in ("cosim", "components", "scenarios"):
        shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__"))
    base = copy / "scenarios" / "sts_nominal.yaml"
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"name: keys\nbase: {base}\naxes:\n  latency_s:\n    key: links.feedback.latency_s\n"
                     "    values: [0.0]\nmetrics: []\n")
    before = _body_fingerprint(copy, sweep)
    assert before.startswith("native:")
    assert _body_fingerprint(copy, sweep) == before  # stable when nothing changed
    for name in ("plant.py", "exudyn_model.py"):
        source = copy / "components" / "body" / name
        original = source.read_bytes()
        source.write_bytes(original + b"\n# edited\n")
        assert _body_fingerprint(copy, sweep) != before, f"editing {name} left the key unchanged"
        source.write_bytes(original)
    assert _body_fingerprint(copy, sweep) == before


def test_a_run_and_the_sweep_key_name_a_native_component_alike():
    """run.json's fingerprint of the body is the one its sweep key is made of (one identity, computed once)."""
    from cosim.sources import native_class
    from cosim.sweep.resolve import Fingerprints

    body = native_class("body")()
    from_sweep = Fingerprints(ROOT / "scenarios", "keys").of("body", {"native": "body"})
    assert body.fingerprint() == from_sweep and from_sweep.startswith("native:")
