"""The scenario reference documents every key of the schema."""

from pathlib import Path

import pytest
import yaml

from cosim.scenario import ComponentSpec, LinkSpec, RecordSpec, Scenario, validate

REFERENCE = Path(__file__).resolve().parents[2] / "docs" / "scenarios.md"


@pytest.mark.parametrize("model", [Scenario, ComponentSpec, LinkSpec, RecordSpec])
def test_every_schema_key_is_documented(model):
    text = REFERENCE.read_text()
    for name, field in model.model_fields.items():
        assert f"`{field.alias or name}`" in text, f"{model.__name__}.{field.alias or name} is not in docs/scenarios.md"


def test_the_complete_example_is_a_valid_scenario():
    text = REFERENCE.read_text()
    example = text.split("## A complete example", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    scenario = validate(yaml.safe_load(example), "docs/scenarios.md")
    assert scenario.links["feedback"].latency_s == 0.005
