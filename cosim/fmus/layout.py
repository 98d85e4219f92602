"""Value references and FMI attributes of every variable of a built FMU.

One ordering shared by the generated C header and ``modelDescription.xml``: the Real value
reference is the index into the instance's Real array, laid out as

``[sample_period_s, parameters..., inputs..., outputs..., states...]``

and the only Integer variable, ``seed`` (present when ``noise_size > 0``), has value
reference 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from .spec import FmuSpec
from .units import check_unit

SAMPLE_PERIOD_NAME = "sample_period_s"
SEED_NAME = "seed"


@dataclass(frozen=True)
class FmuVariable:
    """One ScalarVariable as the builder writes it."""

    name: str
    value_reference: int
    type: str  # "Real" or "Integer"
    causality: str
    variability: str
    initial: str | None
    start: float | int | None
    unit: str
    description: str


@dataclass(frozen=True)
class Layout:
    """All variables plus the offsets of each group in the Real array."""

    variables: tuple[FmuVariable, ...]
    offset_parameters: int
    offset_inputs: int
    offset_outputs: int
    offset_states: int
    n_real: int

    @property
    def real(self) -> tuple[FmuVariable, ...]:
        return tuple(v for v in self.variables if v.type == "Real")


def make_layout(spec: FmuSpec) -> Layout:
    """Assign value references; raise ``ValueError`` on bad names, units or start values."""
    variables: list[FmuVariable] = []
    seen: dict[str, str] = {}

    def add(name, vtype, causality, variability, initial, start, unit, description, group):
        if not isinstance(name, str) or not name or not name.isprintable():
            raise ValueError(f"{spec.model_name}: {group} name {name!r} must be non-empty printable text")
        if name in seen:
            raise ValueError(
                f"{spec.model_name}: variable name {name!r} is used twice ({seen[name]} and {group})"
            )
        seen[name] = group
        check_unit(unit, name)
        if start is not None and vtype == "Real":
            start = float(start)
            if start != start or start in (float("inf"), float("-inf")):
                raise ValueError(f"{spec.model_name}: {group} {name!r}: start value must be finite")
        n_real = sum(v.type == "Real" for v in variables)
        n_int = sum(v.type == "Integer" for v in variables)
        variables.append(
            FmuVariable(name, n_real if vtype == "Real" else n_int, vtype, causality,
                        variability, initial, start, unit, description)
        )

    period_note = (" (the step was discretised for this value; others are rejected)"
                   if spec.sample_period_fixed else "")
    add(SAMPLE_PERIOD_NAME, "Real", "parameter", "fixed", "exact", spec.sample_period_s, "s",
        "period of the sampled step function" + period_note, "built-in parameter")
    offset_parameters = 1
    for port in spec.parameters:
        add(port.name, "Real", "parameter", "fixed", "exact", port.start, port.unit,
            port.description, "parameter")
    offset_inputs = offset_parameters + len(spec.parameters)
    for port in spec.inputs:
        add(port.name, "Real", "input", "continuous", None, port.start, port.unit,
            port.description, "input")
    offset_outputs = offset_inputs + len(spec.inputs)
    for port in spec.outputs:
        # Computed at initialisation, so no start value is declared.
        add(port.name, "Real", "output", "discrete", "calculated", None, port.unit,
            port.description, "output")
    offset_states = offset_outputs + len(spec.outputs)
    for port in spec.states:
        if spec.initial_state is None:
            add(port.name, "Real", "local", "discrete", "exact", port.start, port.unit,
                port.description, "state")
        else:
            add(port.name, "Real", "local", "discrete", "calculated", None, port.unit,
                port.description, "state")
    n_real = offset_states + len(spec.states)
    if spec.noise_size > 0:
        seed = int(spec.extra.get("seed", 0))
        if not -(2**31) <= seed < 2**31:
            raise ValueError(f"{spec.model_name}: extra['seed'] = {seed} does not fit fmi2Integer")
        add(SEED_NAME, "Integer", "parameter", "fixed", "exact", seed, "",
            "seed of the standard-normal noise generator", "built-in parameter")
    return Layout(tuple(variables), offset_parameters, offset_inputs, offset_outputs,
                  offset_states, n_real)


def real_start_values(spec: FmuSpec, layout: Layout) -> list[float]:
    """Values of the Real array after ``fmi2Instantiate`` (outputs take ``Port.start``)."""
    values = [float(v.start) if v.start is not None else 0.0 for v in layout.real]
    for i, port in enumerate(spec.outputs):
        values[layout.offset_outputs + i] = float(port.start)
    for i, port in enumerate(spec.states):
        values[layout.offset_states + i] = float(port.start)
    return values
