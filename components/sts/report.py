"""The post-processing hook of sit-to-stand scenarios: metrics, figures and one HTML page.

Scenarios name it as ``postprocess: components.sts.report:postprocess``. It reads the body's
parameters from the scenario (component ``body``), the force plate (``plate``) and controller
(``controller``) outputs when they were recorded, and writes into the result folder.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from components.body.anthropometrics import BodyParameters

from . import figures
from .metrics import compute
from .signals import Rise

PLATE_SIGNALS = ("force_x", "force_y", "moment_z_ankle", "cop_x", "cop_valid")


def _outputs(frame, component: str, names=None) -> dict[str, np.ndarray] | None:
    prefix = f"{component}."
    found = {c[len(prefix):]: frame[c].to_numpy() for c in frame.columns if c.startswith(prefix)}
    if not found:
        return None
    if names is not None:
        if not all(n in found for n in names):
            return None
        return {n: found[n] for n in names}
    return found


def body_parameters(info: dict) -> BodyParameters:
    """The body the scenario simulated: the ``body`` component's parameters as the body resolves them."""
    return _resolved_body(info)[0]


def _resolved_body(info: dict) -> tuple[BodyParameters, dict]:
    from components.body.plant import resolve_body

    body = info["scenario"]["components"].get("body", {})
    return resolve_body(body.get("parameters") or {}, (body.get("options") or {}).get("table", "de_leva"))


def summarize(result, folder: Path) -> dict:
    """The summary of a sit-to-stand run without figures (for sweeps: many runs, no pictures)."""
    frame = result.frame
    rise = Rise.from_frame(frame, body_parameters(result.info))
    return compute(rise, _outputs(frame, "plate", PLATE_SIGNALS), _outputs(frame, "controller"))


def postprocess(result, folder: Path) -> dict:
    """Compute the summary of a sit-to-stand run and draw its figures into ``folder``."""
    frame = result.frame
    params = body_parameters(result.info)
    rise = Rise.from_frame(frame, params)
    plate = _outputs(frame, "plate", PLATE_SIGNALS)
    controller = _outputs(frame, "controller")
    summary = compute(rise, plate, controller)
    seat_off = summary["seat_off_s"]["value"]
    stand_at = summary["time_to_stand_s"]["value"]
    drawn = [
        figures.joints(rise, folder / "joints.png", seat_off, stand_at),
        figures.fig4_wrench(rise, folder / "fig4_wrench.png", plate, seat_off),
        figures.fig5_momentum(rise, folder / "fig5_angular_momentum.png", seat_off),
        figures.cop(rise, folder / "cop.png", plate, seat_off),
    ]
    seat = _resolved_body(result.info)[1]["seat_height_m"]
    drawn += _stick_figures(rise, folder, seat)
    _html(folder / "report.html", result.info, summary, drawn)
    return summary


def _stick_figures(rise: Rise, folder: Path, seat_height_m: float) -> list[Path]:
    from components.body import drawing

    strip = drawing.draw_strip(rise.params, rise.time, rise.q, folder / "stick_strip.png",
                               seat_height_m=seat_height_m, com=rise.com)
    gif = drawing.animate(rise.params, rise.time, rise.q, folder / "motion.gif", seat_height_m=seat_height_m, com=rise.com)
    return [strip, gif]


def _html(path: Path, info: dict, summary: dict, images: list[Path]) -> None:
    rows = []
    for key, entry in summary.items():
        value = entry.get("value")
        text = "—" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
        verdict = {True: "✓", False: "✗ outside", None: ""}[entry.get("in_range")]
        rows.append(
            f"<tr><td>{html.escape(key)}</td><td>{html.escape(text)} {html.escape(entry.get('unit', ''))}</td>"
            f"<td>{html.escape(entry.get('reference', ''))}</td><td>{verdict}</td></tr>"
        )
    pictures = "\n".join(f'<figure><img src="{p.name}" alt="{p.stem}"><figcaption>{p.stem}</figcaption></figure>' for p in images)
    name = html.escape(info["scenario"].get("name") or Path(info["source"]).stem)
    path.write_text(f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{name}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:auto}} td,th{{padding:2px 10px}}
tr:nth-child(even){{background:#f3f3f3}} img{{max-width:100%}}</style></head>
<body><h1>Sit-to-stand: {name}</h1>
<p>{html.escape(info["scenario"].get("description", ""))}</p>
<p>seed {info["seed"]}; {info["versions"].get("sts-cosim", "")}; machine: {html.escape(str(info["machine"]))}</p>
<h2>Summary</h2><table><tr><th>metric</th><th>value</th><th>human reference</th><th></th></tr>
{"".join(rows)}</table>
<h2>Figures</h2>{pictures}
</body></html>
""")
