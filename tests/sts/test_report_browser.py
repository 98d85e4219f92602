"""The report as a person sees it: the nominal run's report.html opened in headless Chromium.

Checked in the rendered page: no script or console error and no image that failed to load
(recorded by the page's own inline script into ``#page-check``, read back from the DOM the
browser dumps after loading), a screenshot that is not blank, and the key numbers and the
outcome in the rendered text. Skipped, saying so, where no Chromium is installed (``.ci/run``
installs Debian's ``chromium`` when it runs as root).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from cosim.run import run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars", "--no-first-run",
         "--allow-file-access-from-files", "--virtual-time-budget=15000")


def browser() -> str:
    for name in BROWSERS:
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("no Chromium found (tried " + ", ".join(BROWSERS) + "): install Debian's 'chromium' "
                "(.ci/run does so when run as root) to check report.html in a real browser")


class _Page(HTMLParser):
    """Visible text and the attributes of #page-check from a dumped DOM."""

    def __init__(self):
        super().__init__()
        self.text: list[str] = []
        self.check: dict[str, str] = {}
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id") == "page-check":
            self.check = {k: v or "" for k, v in attrs.items()}
        if tag in ("script", "style", "title"):
            self._skip += 1

    def handle_endtag(self, tag):
        if tag in ("script", "style", "title"):
            self._skip -= 1

    def handle_data(self, data):
        if not self._skip:
            self.text.append(data)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    exe = browser()
    out = tmp_path_factory.mktemp("report") / "nominal"
    scenario, base = load_scenario(SCENARIOS / "sts_nominal.yaml", {"components.body.parameters.mass_kg": 93.0})
    result = run_scenario(scenario, base, str(SCENARIOS / "sts_nominal.yaml"), out)
    return exe, out / "report.html", result


def test_report_loads_without_errors_and_every_image_shows(report):
    exe, page, _ = report
    dumped = subprocess.run([exe, *FLAGS, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    assert dumped.returncode == 0, dumped.stderr[-2000:]
    parsed = _Page()
    parsed.feed(dumped.stdout)
    check = parsed.check
    print(json.dumps(check))
    assert check.get("data-loaded") == "1", "the page's load handler did not run"
    assert check["data-errors"] == "0", check.get("data-error-text")
    assert check["data-broken-images"] == ""
    assert int(check["data-images"]) == 6


def test_report_shows_the_outcome_the_numbers_and_the_override(report):
    exe, page, result = report
    dumped = subprocess.run([exe, *FLAGS, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    parsed = _Page()
    parsed.feed(dumped.stdout)
    text = " ".join(" ".join(parsed.text).split())
    summary = result.summary
    assert f"Outcome: {summary['outcome']['value']}" in text
    for key in ("rise_time_s", "peak_feet_vertical_force_bw", "eq1_force_residual_bw", "seat_off_s"):
        assert f"{key} {summary[key]['value']:.4g}" in text, key
    # the subject that was simulated, and the override that made it so
    assert "93 kg, 1.93 m" in text
    assert "components.body.parameters.mass_kg = 93.0" in text
    assert "model mismatch" in text  # the controller's model stayed at 92 kg


def test_report_screenshot_is_not_blank(report, tmp_path):
    import matplotlib.image

    exe, page, _ = report
    shot = tmp_path / "report.png"
    done = subprocess.run([exe, *FLAGS, f"--screenshot={shot}", "--window-size=1200,2400", page.as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    pixels = matplotlib.image.imread(shot)[..., :3]
    grey = pixels.mean(axis=2)
    print(f"screenshot {pixels.shape}, pixel std {grey.std():.3f}, non-white {np.mean(grey < 0.95):.3f}")
    assert grey.std() > 0.05
    assert 0.02 < np.mean(grey < 0.95) < 0.9


@pytest.fixture(scope="module")
def sweep_page(tmp_path_factory):
    """The latency x sampling sweep cut to one period, two latencies and both controllers."""
    import yaml

    from cosim.sweep import run_sweep
    from cosim.sweep.maps import draw_maps

    exe = browser()
    folder = tmp_path_factory.mktemp("sweep")
    spec = yaml.safe_load((SCENARIOS / "sweep_latency_sampling.yaml").read_text())
    spec["base"] = str(SCENARIOS / spec["base"])
    spec["axes"]["period_s"]["values"] = [0.005]
    spec["axes"]["latency_s"]["values"] = [0.0, 0.05]
    sweep_file = folder / "tiny.yaml"
    sweep_file.write_text(yaml.safe_dump(spec))
    run_sweep(sweep_file, folder / "store", executor="serial")
    files = draw_maps(folder / "store")
    return exe, folder / "store" / "report.html", files


def test_sweep_page_loads_with_its_maps_table_and_disagreements(sweep_page):
    import pandas as pd

    exe, page, files = sweep_page
    assert page in files
    dumped = subprocess.run([exe, *FLAGS, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    parsed = _Page()
    parsed.feed(dumped.stdout)
    check = parsed.check
    assert check.get("data-loaded") == "1" and check["data-errors"] == "0", check.get("data-error-text")
    assert check["data-broken-images"] == ""
    maps = [f for f in files if f.suffix == ".png"]
    assert int(check["data-images"]) == len(maps) > 0
    text = " ".join(" ".join(parsed.text).split())
    table = pd.read_parquet(page.parent / "table.parquet")
    wins = int(table["success"].fillna(False).astype(bool).sum())
    assert f"4 runs planned" in text and f"success (outcome == \"stood\"): {wins} of 4" in text
    assert "Disagreement with the prediction" in text and "Every run" in text
    for outcome in table["outcome"].dropna():
        assert outcome in text
