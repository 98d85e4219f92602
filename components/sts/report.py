"""The post-processing hook of sit-to-stand scenarios: metrics, figures and one HTML page.

Scenarios name it as ``postprocess: components.sts.report:postprocess``. It reads the body's
resolved parameters from the scenario (component ``body``), the force plate (``plate``) and
controller (``controller``) outputs when they were recorded, and writes into the result folder.
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from components.body.anthropometrics import BodyParameters
from components.body.plant import resolve_body
from cosim.page import CHECK_ELEMENT, LOAD_CHECK, STYLE

from . import balance, figures, validity
from .metrics import compute, metric
from .signals import Rise

PLATE_SIGNALS = ("force_x", "force_y", "moment_z_ankle", "cop_x", "cop_valid")
PLATE_INPUTS = ("ground_fx", "ground_fy", "ground_mz", "chair_fx", "chair_fy", "chair_mz")

#: What each figure shows, for its caption.
CAPTIONS = {
    "joints": "Joint angles, velocities and per-leg torques against time; seat-off (dashed) and the start of "
              "standing (dotted).",
    "fig4_wrench": "Paper Fig. 4: the wrench under chair and feet as a plate measures it (processed offline, "
                   "zero-phase 5 Hz) against the inertial − gravity wrench computed from the joint angles alone "
                   "(filtered and differentiated the same way), at the record's rate; the residual leaves out 0.25 s at "
                   "either end; thin: the exact wrench and the plate component's causal output.",
    "fig5_angular_momentum": "Paper Fig. 5: angular momentum about the whole-body centre of mass.",
    "cop": "Centre of pressure of the feet and ZMP from seat-off on, against the base of support; x from the "
           "ankle's projection on the floor, forward positive.",
    "stick_strip": "Postures at equal time intervals (segments, CoM); the seat surface is the only part of the "
                   "chair that is modelled.",
    "motion": "The rise as an animation.",
}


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


def _component(info: dict, name: str) -> dict:
    return info["scenario"]["components"].get(name) or {}


def body_settings(info: dict) -> dict:
    """The body's parameters as the body resolved them (its defaults where the scenario is silent)."""
    return _resolved_body(info)[1]


def body_parameters(info: dict) -> BodyParameters:
    """The body the scenario simulated: the ``body`` component's parameters as the body resolves them."""
    return _resolved_body(info)[0]


def _resolved_body(info: dict) -> tuple[BodyParameters, dict]:
    body = _component(info, "body")
    return resolve_body(body.get("parameters") or {}, (body.get("options") or {}).get("table", "de_leva"))


def controller_model(info: dict) -> tuple[float, float] | None:
    """Mass (kg) and height (m) of a builtin controller's internal model, its defaults included; None otherwise."""
    controller = _component(info, "controller")
    if controller.get("fmu") not in ("builtin:qp_controller", "builtin:pd_controller"):
        return None
    from components.controller.qp_controller import controller_body

    options = controller.get("options", {})
    model = controller_body(**{k: options[k] for k in ("mass_kg", "height_m", "table") if k in options}).params
    return model.mass_kg, model.height_m


def torque_limits(info: dict) -> tuple[float, float, float] | None:
    """The controller's torque limits (N·m), for the builtin controllers; None otherwise."""
    controller = _component(info, "controller")
    if controller.get("fmu") not in ("builtin:qp_controller", "builtin:pd_controller"):
        return None
    from components.controller.parameters import TORQUE_LIMIT_PER_KG
    from components.controller.qp_controller import controller_body

    options = controller.get("options", {})
    mass = controller_body(options.get("mass_kg", 75.0), options.get("height_m", 1.75),
                           options.get("table", "de_leva")).total_mass_kg
    given = {**options.get("parameters", {}), **controller.get("parameters", {})}
    return tuple(float(given.get(f"tau_max_{j}", TORQUE_LIMIT_PER_KG[f"tau_max_{j}"] * mass))
                 for j in ("ankle", "knee", "hip"))


def _summary(frame, info: dict) -> tuple[dict, Rise, dict | None, object | None]:
    foot_model = (_component(info, "body").get("options") or {}).get("foot_model", "welded")
    rise = Rise.from_frame(frame, body_parameters(info), foot_model=foot_model)
    plate = _outputs(frame, "plate", PLATE_SIGNALS)
    inputs = _outputs(frame, "plate", PLATE_INPUTS)
    plate_input = None if inputs is None else np.column_stack(
        [inputs[f"ground_{c}"] + inputs[f"chair_{c}"] for c in ("fx", "fy", "mz")])
    setting = validity.Setting.from_parameters(body_settings(info), foot_model, torque_limits(info))
    # Without a plate's inputs, eq. (1) is checked on the body's contact wrench.
    check = balance.check(rise, plate_input)
    summary = compute(rise, plate, _outputs(frame, "controller"), setting, check)
    model = controller_model(info)
    if model is not None:
        # a controller model that is not the body is a study's choice: stated in every summary
        body = body_settings(info)
        summary["controller_model_matches_body"] = metric(bool(model == (body["mass_kg"], body["height_m"])))
    return summary, rise, plate, check


def summarize(result, folder: Path) -> dict:
    """The summary of a sit-to-stand run without figures (for sweeps: many runs, no pictures)."""
    return _summary(result.frame, result.info)[0]


def postprocess(result, folder: Path) -> dict:
    """Compute the summary of a sit-to-stand run and draw its figures into ``folder``."""
    summary, rise, plate, check = _summary(result.frame, result.info)
    seat_off = summary["seat_off_s"]["value"]
    stand_at = summary["time_to_stand_s"]["value"]
    drawn = [
        figures.joints(rise, folder / "joints.png", seat_off, stand_at),
        figures.fig4_wrench(rise, folder / "fig4_wrench.png", check, plate, seat_off),
        figures.fig5_momentum(rise, folder / "fig5_angular_momentum.png", seat_off),
        figures.cop(rise, folder / "cop.png", plate, seat_off),
    ]
    drawn += _stick_figures(rise, folder, body_settings(result.info)["seat_height_m"])
    write_html(folder / "report.html", result.info, summary, drawn)
    return summary


def _stick_figures(rise: Rise, folder: Path, seat_height_m: float) -> list[Path]:
    from components.body import drawing

    strip = drawing.draw_strip(rise.params, rise.time, rise.q, folder / "stick_strip.png",
                               seat_height_m=seat_height_m, com=rise.com)
    gif = drawing.animate(rise.params, rise.time, rise.q, folder / "motion.gif", seat_height_m=seat_height_m, com=rise.com)
    return [strip, gif]


def overrides(info: dict) -> dict | None:
    """Keys of the simulated scenario that differ from its file (``--set``), or None if unknown."""
    from cosim.scenario import load_scenario

    try:
        written, _ = load_scenario(info["source"])
    except Exception:  # noqa: BLE001 - the file moved or is not a scenario: say "unknown"
        return None
    found: dict = {}

    def walk(a, b, key):
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{key}.{k}" if key else str(k))
        elif a != b:
            found[key] = b

    walk(written.model_dump(mode="json", by_alias=True), info["scenario"], "")
    return found


def _text(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _setup_rows(info: dict) -> list[tuple[str, str]]:
    body = body_settings(info)
    body_options = _component(info, "body").get("options", {})
    params = body_parameters(info)
    controller = _component(info, "controller")
    options = controller.get("options", {})
    rows = [
        ("subject", f"{body['mass_kg']:g} kg, {body['height_m']:g} m ({body_options.get('table', 'de_leva')} table); "
                    f"shank {params.shank.length_m:.3f} m, thigh {params.thigh.length_m:.3f} m, HAT {params.hat.length_m:.3f} m"),
        ("chair", f"seat at {body['seat_height_m']:.3g} m, contact {'on' if body['seat_contact'] else 'off'}, "
                  f"friction {body['friction_coefficient']:g}; start seated: {body['start_seated']}, "
                  f"trunk {body['trunk_angle_rad']:g} rad, "
                  + (f"knee {body['knee_angle_rad']:g} rad" if body["knee_angle_rad"]
                     else f"ankles {100 * body['ankle_behind_knee_m']:g} cm behind the knees")),
        ("feet", f"{body_options.get('foot_model', 'welded')}, heel {params.heel_x_m:.3f} m to toe {params.toe_x_m:.3f} m "
                 f"from the ankle, ground friction {body['ground_friction_coefficient']:g}"),
        ("controller", f"{controller.get('fmu') or controller.get('native')}, period {controller.get('period_s')} s; "
                       f"options {options or '{}'}; parameters {controller.get('parameters') or '{}'}"),
    ]
    model = controller_model(info)
    if model is not None and (model[0] != body["mass_kg"] or model[1] != body["height_m"]):
        rows.append(("model mismatch", f"the controller's model is {model[0]:g} kg, {model[1]:g} m; "
                                       f"the body is {body['mass_kg']:g} kg, {body['height_m']:g} m"))
    links = info.get("links", {})
    rows.append(("links", ", ".join(f"{n}: latency {v['latency_s']:g} s" for n, v in links.items()) or "none"))
    return rows


def write_html(path: Path, info: dict, summary: dict, images: list[Path]) -> None:
    """One self-contained page: what was run, the outcome, every metric, the checks, the figures.

    An inline script records script errors and images that fail to load into
    ``#page-check`` (``data-errors``, ``data-broken-images``), so that a browser test can read
    them from the rendered page.
    """
    esc = html.escape
    rows = []
    checks = []
    for key, entry in summary.items():
        if key.startswith("check_"):
            checks.append(
                f"<tr><td>{esc(key[6:])}</td><td>{esc(_text(entry['value']))} {esc(entry.get('unit', ''))}</td>"
                f"<td>{'violated' if entry.get('violated') else 'ok'}</td><td>{esc(_text(entry.get('first_s')))}</td>"
                f"<td>{'yes' if entry.get('invalidates') else 'no (reported)'}</td><td>{esc(entry.get('description', ''))}</td></tr>")
            continue
        verdict = {True: "✓ in range", False: "✗ outside", None: ""}[entry.get("in_range")]
        if entry.get("not_rated"):
            verdict = f"not rated: {entry['not_rated']}"
        rows.append(f"<tr><td>{esc(key)}</td><td>{esc(_text(entry.get('value')))}</td><td>{esc(entry.get('unit', ''))}</td>"
                    f"<td>{esc(entry.get('reference', ''))}</td><td>{esc(verdict)}</td></tr>")
    setup = "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in _setup_rows(info))
    changed = overrides(info)
    if changed is None:
        override_text = "unknown (the scenario file could not be read again)"
    elif not changed:
        override_text = "none: the scenario file as written"
    else:
        override_text = "; ".join(f"{k} = {v}" for k, v in changed.items())
    versions = ", ".join(f"{k} {v}" for k, v in info.get("versions", {}).items())
    pictures = "\n".join(
        f'<figure><img src="{esc(p.name)}" alt="{esc(p.stem)}"><figcaption><b>{esc(p.name)}</b>: '
        f'{esc(CAPTIONS.get(p.stem, ""))}</figcaption></figure>' for p in images)
    name = esc(info["scenario"].get("name") or Path(info["source"]).stem)
    outcome = summary["outcome"]["value"]
    why = summary.get("invalid_because", {}).get("value")
    motion = summary.get("motion", {}).get("value")
    outcome_line = f"<b>{esc(str(outcome))}</b>" + (f" — the motion: {esc(str(motion))}; invalid because {esc(why)}" if why else "")
    path.write_text(f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{name}</title>
{STYLE}
{LOAD_CHECK}</head>
<body><h1>Sit-to-stand: {name}</h1>
<p class="outcome">Outcome: {outcome_line}</p>
<h2>What was simulated</h2>
<table>{setup}
<tr><th>overrides</th><td>{esc(override_text)}</td></tr>
<tr><th>scenario file</th><td>{esc(str(info["source"]))}: “{esc(info["scenario"].get("description", ""))}” (as written in the file)</td></tr>
<tr><th>run</th><td>seed {info["seed"]}, step {info["scenario"].get("step_s")} s, {info["scenario"].get("duration_s")} s simulated;
machine: {esc(str(info.get("machine", "")))}</td></tr>
<tr><th>versions</th><td>{esc(versions)}</td></tr></table>
<h2>Summary</h2>
<p>Verdicts against the human ranges are given only for a completed rise (outcome <i>stood</i>).</p>
<table><tr><th>metric</th><th>value</th><th>unit</th><th>human reference</th><th>verdict</th></tr>
{"".join(rows)}</table>
<h2>Physical validity</h2>
<table><tr><th>check</th><th>worst</th><th>status</th><th>first (s)</th><th>invalidates</th><th>what</th></tr>
{"".join(checks)}</table>
<h2>Figures</h2>{pictures}
{CHECK_ELEMENT}
</body></html>
""")
