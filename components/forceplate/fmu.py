"""The force plate as an FMI 2.0 Co-Simulation FMU (entry point ``forceplate``)."""

from __future__ import annotations

from pathlib import Path

from cosim.fmus.spec import FmuSpec
from components.forceplate.model import build_sensor_functions
from components.forceplate.parameters import CHANNELS, INPUTS, OUTPUTS, PARAMETERS, BuildOptions


def forceplate_spec(options: BuildOptions = BuildOptions()) -> FmuSpec:
    """The FMU description for one set of build options (see ``README.md``)."""
    functions = build_sensor_functions(options)
    filter_text = (
        f"order-{options.filter_order} Butterworth low-pass at {options.cutoff_hz:g} Hz"
        if options.filter_order else "no low-pass filter"
    )
    return FmuSpec(
        model_name="forceplate",
        step=functions.step,
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        states=functions.states,
        sample_period_s=options.sample_period_s,
        # The filter coefficients hold only at the design rate: refuse any other period.
        sample_period_fixed=True,
        initial_state=functions.initial_state,
        noise_size=len(CHANNELS),
        description=(
            f"Force plate under chair and subject, sampled at {options.sample_rate_hz:g} Hz, "
            f"{filter_text}, up to {options.max_delay_samples} samples of delay "
            f"(build options: rebuild to change them)."
        ),
    )


def build_forceplate(out_dir: Path, **options) -> Path:
    """Build (or reuse from the cache) the force plate FMU.

    Parameters
    ----------
    out_dir : Path
        Directory that receives the ``.fmu``.
    **options
        Fields of :class:`~components.forceplate.parameters.BuildOptions`:
        ``sample_rate_hz`` (100.0), ``cutoff_hz`` (5.0), ``filter_order`` (6),
        ``max_delay_samples`` (10). Each distinct set is its own cached file
        ``forceplate-<hash>.fmu``.

    Returns
    -------
    Path
        The ``.fmu`` file.
    """
    from cosim.fmus import build_fmu  # the builder compiles C; import it only when building

    unknown = set(options) - set(BuildOptions.__dataclass_fields__)
    if unknown:
        raise TypeError(
            f"build_forceplate: unknown build option(s) {sorted(unknown)} "
            f"(known: {sorted(BuildOptions.__dataclass_fields__)})"
        )
    return build_fmu(forceplate_spec(BuildOptions(**options)), Path(out_dir))
