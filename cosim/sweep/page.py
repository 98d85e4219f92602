"""One HTML page of a sweep: what was swept, the maps, where the prediction disagrees, the table.

Written by :func:`cosim.sweep.maps.draw_maps` into ``<sweep>/report.html`` next to the maps;
it checks itself when a browser opens it (:mod:`cosim.page`).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import pandas as pd

from ..page import CHECK_ELEMENT, LOAD_CHECK, STYLE

#: Table columns that are bookkeeping, not results.
HIDDEN = ("key", "started", "scenario", "point")


def _table(frame: pd.DataFrame) -> str:
    shown = frame[[c for c in frame.columns if c not in HIDDEN]]
    return shown.to_html(index=False, na_rep="—", float_format=lambda v: f"{v:.4g}", border=0, escape=True)


def _values(axis) -> str:
    values = getattr(axis, "values", None)
    if values is None:
        return ", ".join(f"{k} {v}" for k, v in axis.model_dump(exclude_none=True).items() if k not in ("key", "unit"))
    return ", ".join(map(str, values))


def write_page(folder: str | Path, maps: list[Path], spec, table: pd.DataFrame) -> Path:
    """``folder/report.html``: counts, each map, the disagreements with the prediction, every run."""
    folder = Path(folder)
    esc = html.escape
    complete = int((table["status"] == "complete").sum())
    failed = int((table["status"] == "failed").sum())
    lines = [f"{len(table)} runs planned, {complete} complete, {failed} failed"]
    if "success" in table and table["success"].notna().any():
        wins = int(table["success"].fillna(False).astype(bool).sum())
        lines.append(f"success ({esc(spec.success or '')}): {wins} of {len(table)}")
    axes = "; ".join(f"{esc(name)}: {esc(_values(axis))} {esc(axis.unit or '')}" for name, axis in spec.axes.items())
    pictures = "\n".join(f'<figure><img src="{esc(p.relative_to(folder).as_posix())}" alt="{esc(p.stem)}">'
                         f'<figcaption>{esc(p.stem.removeprefix("map_"))} over {esc(spec.map.x or "")} × '
                         f'{esc(spec.map.y or "")}{"; circles: the prediction disagrees" if spec.prediction else ""}'
                         f'</figcaption></figure>' for p in maps)
    disagreements = ""
    found = folder / "maps" / "disagreements.json"
    if found.is_file():
        report = json.loads(found.read_text())
        rows = pd.DataFrame(report.get("rows", []))
        disagreements = (f"<h2>Disagreement with the prediction</h2><p>{report['disagreements']} of {report['points']} "
                         f"points: simulated {esc(report.get('compared', ''))} against the predicted stability.</p>"
                         + (_table(rows) if len(rows) else ""))
    errors = ""
    if failed:
        counts = table.loc[table["status"] == "failed", "error"].value_counts()
        errors = "<h2>Failures</h2><ul>" + "".join(f"<li>{n} × {esc(str(r))}</li>" for r, n in counts.items()) + "</ul>"
    name = esc(spec.name or folder.name)
    path = folder / "report.html"
    path.write_text(f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{name}</title>
{STYLE}
{LOAD_CHECK}</head>
<body><h1>Sweep: {name}</h1>
<p>{esc(spec.description or "")}</p>
<p class="outcome">{"; ".join(lines)}</p>
<p>axes: {axes}</p>
<h2>Maps</h2>{pictures}
{disagreements}
{errors}
<h2>Every run</h2>{_table(table)}
{CHECK_ELEMENT}
</body></html>
""")
    return path
