"""Scenario-level named values: stated once, referred to from components, resolved before the schema."""

import pytest

from cosim.errors import ScenarioError
from cosim.scenario import validate


def _scenario(values, parameters):
    return {"step_s": 0.001, "duration_s": 1.0, "values": values,
            "components": {"body": {"native": "body", "parameters": parameters}}}


def test_references_and_derived_values_resolve_to_numbers():
    scenario = validate(_scenario({"mass_kg": "${bmi * height_m ** 2}", "height_m": 1.8, "bmi": 20.0},
                                  {"mass_kg": "$mass_kg", "height_m": "${height_m}", "seat_height_m": "${0.25 * height_m}"}),
                        "s.yaml")
    assert scenario.values == {"mass_kg": pytest.approx(64.8), "height_m": 1.8, "bmi": 20.0}
    assert scenario.components["body"].parameters == {"mass_kg": pytest.approx(64.8), "height_m": 1.8,
                                                      "seat_height_m": pytest.approx(0.45)}
    dumped = scenario.model_dump(mode="json", by_alias=True)
    assert "$" not in repr(dumped), "the resolved scenario holds plain numbers"


def test_a_scenario_without_values_is_unchanged():
    raw = {"step_s": 0.001, "duration_s": 1.0, "components": {"body": {"native": "body", "parameters": {"mass_kg": 70}}}}
    assert validate(raw, "s.yaml").components["body"].parameters == {"mass_kg": 70}


@pytest.mark.parametrize("values, parameters, key, message", [
    ({"a": "${b}", "b": "${a}"}, {}, "values.a", "cycle"),
    ({"a": "${c + 1}"}, {}, "values.a", "'c' is not a name in values"),
    ({"a": "${__import__('os')}"}, {}, "values.a", "only these functions"),
    ({"a": "${1 / 0}"}, {}, "values.a", "division by zero"),
    ({"a": "text"}, {}, "values.a", "expected a number"),
    ({"a": 1.0}, {"mass_kg": "$b"}, "components.body.parameters.mass_kg", "'b' is not a name in values"),
])
def test_bad_values_are_one_line_naming_the_key(values, parameters, key, message):
    with pytest.raises(ScenarioError) as info:
        validate(_scenario(values, parameters), "s.yaml")
    text = str(info.value)
    assert text.startswith(f"s.yaml: {key}: ") and message in text and "\n" not in text


def test_a_sweep_key_on_a_value_moves_every_reference():
    from cosim.scenario import apply_overrides

    raw = _scenario({"height_m": 1.8}, {"height_m": "$height_m"})
    moved = validate(apply_overrides(raw, {"values.height_m": 1.6}, "s.yaml"), "s.yaml")
    assert moved.components["body"].parameters["height_m"] == 1.6


def test_the_report_states_a_controller_model_that_is_not_the_body():
    from components.body.anthropometrics import DEFAULT_HEIGHT_M, DEFAULT_MASS_KG
    from components.sts.report import _setup_rows, controller_model

    info = {"scenario": {"components": {
        "body": {"native": "body", "parameters": {"mass_kg": 110.0, "height_m": 1.75}},
        "controller": {"fmu": "builtin:qp_controller", "options": {}}}}, "links": {}}
    # left out, the options are the builder's defaults: the body's default subject (one home)
    assert controller_model(info) == (DEFAULT_MASS_KG, DEFAULT_HEIGHT_M)
    rows = dict(_setup_rows(info))
    assert f"{DEFAULT_MASS_KG:g} kg" in rows["model mismatch"] and "110 kg" in rows["model mismatch"]
    info["scenario"]["components"]["controller"]["options"] = {"mass_kg": 110.0, "height_m": 1.75}
    assert "model mismatch" not in dict(_setup_rows(info))
