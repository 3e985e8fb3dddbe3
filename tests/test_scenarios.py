"""Scenario files: the registry, overrides, and one clear error per kind of bad input."""

import pytest

from trackctl import scenarios
from trackctl.errors import ScenarioError
from trackctl.scenarios.load import apply_overrides, parse_override


def load(*overrides):
    return scenarios.load_named("planar2-ctc", list(overrides))


@pytest.mark.parametrize("name", scenarios.bundled())
def test_bundled_scenarios_validate_and_build(name):
    scenario = scenarios.load_named(name)
    assert scenario.name == name, "a bundled scenario's name must equal its file stem"
    parts = scenarios.build(scenario)
    assert parts.controllers


def test_planar2_ctc_has_the_issue_setup():
    s = load()
    assert s.sample_time == pytest.approx(1e-3) and s.duration == pytest.approx(10.0)
    assert set(s.controllers) == {"pd", "pid", "ctc"}
    assert s.plant.payload == pytest.approx(1.2 * s.nominal.payload)
    assert s.nominal.gravity == s.plant.gravity, "only the payload differs"


def test_overrides_set_values_and_units():
    s = load(
        "plant.payload=1.5",
        "controllers.pd.kp=[200,200]",
        "sample_time='500 us'",
        "plant_step=0.0005",
    )
    assert s.plant.payload == 1.5
    assert s.controllers["pd"].kp == [200.0, 200.0]
    assert s.sample_time == pytest.approx(5e-4)


def test_parse_override_falls_back_to_string():
    assert parse_override("trajectory.kind=quintic") == (["trajectory", "kind"], "quintic")
    assert parse_override("a.b=[1, 2.5]") == (["a", "b"], [1, 2.5])
    with pytest.raises(ValueError, match="KEY=VALUE"):
        parse_override("plant.payload")
    with pytest.raises(ValueError, match="is a value, not a table"):
        apply_overrides({"a": 1}, ["a.b=2"])


BAD = [
    (["plant.no_such_key=1"], "plant.no_such_key", "unknown key 'no_such_key'"),
    (["no_such_top=1"], "no_such_top", "unknown key"),
    (["controllers.pd.kq=1"], "controllers.pd.kq", "unknown key 'kq'"),
    (["trajectory.amplitude=['30 deg', '45 kg']"], "trajectory.amplitude", "not a angle unit"),
    (["sample_time='1 kg'"], "sample_time", "not a time unit"),
    (["plant.payload='heavy'"], "plant.payload", "expected a number"),
    (["plant.payload=-1"], "plant.payload", "greater than or equal to 0"),
    (["plant.friction=[0.1]"], "plant.friction", "at least 2"),
    (
        ["controllers.pd.kp=[1,2,3]"],
        "controllers.pd.kp",
        "expected 2 values (one per joint), got 3",
    ),
    (["controllers.pd.kind='lqr'"], "controllers.pd.kind", "unknown controller kind 'lqr'"),
    (["trajectory.amplitude=[0.1,0.2,0.3]"], "trajectory", "has 3 channels"),
    (["plant_step=0.0003"], "sample_time", "integer multiple"),
    (["duration=0.0105"], "sample_time", "whole number of control periods"),
    (["nominal.payload=[1]"], "nominal.payload", "valid number"),
    (["controllers.pid.u_limit=0"], "controllers.pid.u_limit", "must be positive"),
]


@pytest.mark.parametrize("overrides, key, message", BAD, ids=[b[1] + ":" + b[2][:20] for b in BAD])
def test_bad_input_names_file_key_and_expectation(overrides, key, message):
    with pytest.raises(ScenarioError) as err:
        scenarios.build(load(*overrides))
    text = str(err.value)
    assert err.value.key == key, text
    assert message in text, text
    assert text.startswith("planar2-ctc.toml"), text
    assert "\n" not in text


def test_toml_syntax_error_names_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("name = \n")
    with pytest.raises(ScenarioError, match="broken.toml: not valid TOML"):
        scenarios.load(bad)


def test_unknown_scenario_lists_bundled():
    with pytest.raises(ScenarioError, match="planar2-ctc"):
        scenarios.find("no-such-scenario")
