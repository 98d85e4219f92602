"""``cosim analyze``: the motion analysis of a recording as a verb of the ``cosim`` command.

Registered through the entry point group ``cosim.commands`` (see ``pyproject.toml``), so the
generic command knows nothing of sit-to-stand.
"""

from __future__ import annotations

from pathlib import Path


def register(verbs) -> None:
    """Add the ``analyze`` verb to the ``cosim`` command's sub-parsers."""
    p = verbs.add_parser("analyze", help="reconstruct a recorded rise from markers: joints, wrench, momentum, ZMP")
    p.add_argument("markers", help="marker file (.trc or .c3d)")
    p.add_argument("--forces", help="force plate recording (.csv in the model frame, or .c3d)")
    p.add_argument("--mass", type=float, required=True, metavar="KG", help="subject mass")
    p.add_argument("--height", type=float, metavar="M", help="subject height (default: from the markers)")
    p.add_argument("--marker-map", help="YAML marker map (default: a shipped map that fits the file)")
    p.add_argument("--lengths", choices=("measured", "table"), default="measured",
                   help="segment lengths from the markers or from the tables (needs --height)")
    p.add_argument("--table", choices=("de_leva", "winter"), default="de_leva", help="anthropometric table")
    p.add_argument("--vertical-axis", choices=("x", "y", "z"), help="lab up axis (default: from the file)")
    p.add_argument("--cutoff-hz", type=float, default=5.0, help="low-pass cut-off (default 5 Hz)")
    p.add_argument("--max-gap-frames", type=int, default=10, help="longest marker gap interpolated (default 10)")
    p.add_argument("--anterior", metavar="X,Y,Z", help="lab direction the subject faces, e.g. 1,0,0 (write --anterior=-1,0,0 for a "
                   "leading minus; default: from the data)")
    p.add_argument("--format", choices=("csv", "parquet"), default="csv", help="trajectory table format")
    p.add_argument("--compare", action="append", metavar="TABLE",
                   help="a run's results.parquet (or another trajectories table) to draw beside the recording, "
                   "aligned at seat-off (repeatable)")
    p.add_argument("--rise", type=int, metavar="K", help="recorded rise to compare (default: the first complete one)")
    p.add_argument("--model", choices=("3r", "full-body", "both"), default="3r",
                   help="3r: the planar 3-R model only (default); full-body or both: also the 36-DOF reconstruction, "
                   "Fig. 4/5 with both models and their differences in summary.json")
    p.add_argument("--full-body-map", metavar="MAP.yaml", help="full-body marker map (default: a shipped map that fits the file)")
    p.add_argument("--out", help="result folder (default: results/analysis-<markers stem>)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(handler=analyze)


def analyze(args) -> int:
    """``cosim analyze``: reconstruct a recording and write its result folder."""
    from cosim.cli import console_for
    from cosim.errors import ScenarioError
    from cosim.outdir import check_out, write_result_folder

    from . import AnalysisOptions, analyze_recording
    from .output import write_analysis

    console = console_for(args.quiet)
    anterior = None
    if args.anterior:
        try:
            anterior = tuple(float(v) for v in args.anterior.split(","))
        except ValueError:
            anterior = ()
        if len(anterior) != 3:
            raise ScenarioError("--anterior", args.anterior, "expected three numbers X,Y,Z (e.g. 1,0,0)")
    if args.max_gap_frames < 0:
        raise ScenarioError("--max-gap-frames", str(args.max_gap_frames), "expected a number of frames >= 0")
    options = AnalysisOptions(cutoff_hz=args.cutoff_hz, max_gap_frames=args.max_gap_frames, lengths=args.lengths,
                              table=args.table, vertical_axis=args.vertical_axis, anterior=anterior)
    if args.model != "3r":  # checked before anything is computed or written
        from components.fullbody.markermap import load_full_body_map

        full_body_map = None if args.full_body_map is None else load_full_body_map(args.full_body_map)
    out = check_out(args.out or Path("results") / f"analysis-{Path(args.markers).stem}")
    try:
        analysis = analyze_recording(args.markers, args.mass, args.height, args.forces, args.marker_map, options)
    except ValueError as exc:  # body parameters out of range (mass, height)
        raise ScenarioError(args.markers, "subject", str(exc)) from None
    full = None
    if args.model != "3r":  # the paper's 36-DOF reconstruction beside the 3-R one (Fig. 4, 5)
        from components.fullbody.analysis import analyze_full_body
        from components.fullbody.output import write_full_body

        full = analyze_full_body(analysis, full_body_map, args.height)
    written: dict = {}
    compared: list[str] = []

    def fill(folder: Path) -> None:
        written.update(write_analysis(analysis, folder, args.format))
        if full is not None:
            written.update(write_full_body(analysis, full, folder, args.format))
        if args.compare:
            from .compare import write_comparison

            files, lines = write_comparison(analysis, args.compare, folder, None if args.rise is None else args.rise - 1)
            written.update(files)
            compared.extend(lines)

    write_result_folder(out, fill, kind="analysis")
    rec = analysis.reconstruction
    if full is not None:
        console.print(f"full body ({full.model.params.n_dof - 6} + 6 DOF): marker residual "
                      f"{1e3 * full.reconstruction.overall_rms_m:.1f} mm RMS")
    console.print(f"{args.markers}: {analysis.markers.n_frames} frames, map '{analysis.marker_map.name}', "
                  f"landmark residual {1e3 * rec.residual_rms_m.mean():.1f} mm RMS (max {1e3 * rec.residual_max_m.max():.1f} mm)")
    for k, rise in enumerate(analysis.rises, start=1):
        if rise.complete:
            console.print(f"  rise {k}: onset {rise.onset_s:.2f} s, seat-off {rise.seat_off_s:.2f} s ({rise.seat_off_source}), "
                          f"standing {rise.standing_s:.2f} s, duration {rise.duration_s:.2f} s")
        else:
            console.print(f"  rise {k}: seat-off {rise.seat_off_s:.2f} s ({rise.seat_off_source}); cut by the recording's "
                          "edge: no onset, standing or duration, left out of the statistics")
    for line in compared:
        console.print(f"  compared: {line}")
    console.print(f"results: {out}")
    for name in sorted(written):
        console.print(f"  {written[name].name}")
    return 0
