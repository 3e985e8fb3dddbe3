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
    (["trajectory.amplitude=['30 deg', '45 kg']"], "trajectory.amplitude", "not a unit of angle"),
    (["sample_time='1 kg'"], "sample_time", "not a unit of time"),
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
    (["duration=0.0105"], "duration", "whole number of control periods"),
    (["seed=-1"], "seed", "greater than or equal to 0"),
    (["nominal.payload=[1]"], "nominal.payload", "valid number"),
    (["controllers.pid.u_limit=0"], "controllers.pid.u_limit", "must be positive"),
]


def test_toml_syntax_error_names_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("name = \n")
    with pytest.raises(ScenarioError, match="broken.toml: not valid TOML"):
        scenarios.load(bad)


def test_unknown_scenario_lists_bundled():
    with pytest.raises(ScenarioError, match="planar2-ctc"):
        scenarios.find("no-such-scenario")


BAD_CHAINS = [
    (["sensor.noise=3"], "sensor.noise", "expected a stage table with a kind"),
    (["sensor.order=['lag']"], "sensor.order", "must list each stage once"),
    (["sensor.lag.kind='lagg'"], "sensor.lag.kind", "unknown sensor kind 'lagg'"),
    (["sensor.lag.delay=3"], "sensor.lag.delay", "unknown key 'delay'"),
    (["sensor.lag.probabilities=[0.5,0.6]"], "sensor.lag", "probabilities must sum to 1"),
    (["sensor.encoder.channels=[0,7]"], "sensor.encoder.channels", "channel 7 does not exist"),
    (["sensor.encoder.resolution=0.001"], "sensor.encoder.resolution", "exactly one of"),
    (["sensor.noise.alpha=1.0"], "sensor.noise.alpha", "less than 1"),
    (
        ["sensor.velocity.cutoff='30 kg'"],
        "sensor.velocity.cutoff",
        "not a unit of angular frequency",
    ),
    (
        ["sensor.velocity.method='lowpass'", "sensor.velocity.cutoff=-1"],
        "sensor.velocity.cutoff",
        "greater than 0",
    ),
    (
        ["sensor.lag.serious=[{start=0.8, stop=0.8205, lag=0.2}]"],
        "sensor.lag.serious[0].stop",
        "whole number of control periods",
    ),
    (
        ["actuator.limit.limit=[1,2,3]"],
        "actuator.limit.limit",
        "expected 2 values (one per input), got 3",
    ),
    (
        ["actuator.fault={kind='effectiveness', events=[{t=8.0, channel=2, value=0.2}]}"],
        "actuator.fault.events[0].channel",
        "channel 2 does not exist",
    ),
    (
        ["actuator.fault={kind='effectiveness', events=[{t=8.0, value=1.5}]}"],
        "actuator.fault.events[0].value",
        "must lie in [0, 1]",
    ),
]


CASES = [("planar2-ctc", *row) for row in BAD] + [("planar2-sensing", *row) for row in BAD_CHAINS]


@pytest.mark.parametrize(
    "name, overrides, key, message", CASES, ids=[f"{c[2]}:{c[3][:20]}" for c in CASES]
)
def test_bad_input_names_file_key_and_expectation(name, overrides, key, message):
    with pytest.raises(ScenarioError) as err:
        scenarios.build(scenarios.load_named(name, overrides))
    text = str(err.value)
    assert err.value.key == key, text
    assert message in text, text
    assert text.startswith(f"{name}.toml"), text
    assert "\n" not in text


def test_chain_order_key_reorders_stages():
    s = scenarios.load_named(
        "planar2-sensing", ["sensor.order=['lag', 'noise', 'encoder', 'velocity']"]
    )
    assert [name for name, _ in s.sensor.stages] == ["lag", "noise", "encoder", "velocity"]


def test_empty_tables_mean_ideal_sensing():
    parts = scenarios.build(scenarios.load_named("planar2-sensing", ["sensor={}", "actuator={}"]))
    assert parts.sensor.stages == () and parts.actuator.stages == ()


def test_several_problems_are_listed_on_one_line():
    """Switching the trajectory kind leaves two keys missing and two unknown: the first
    three are named, the fourth counted."""
    with pytest.raises(ScenarioError) as err:
        load("trajectory.kind=quintic")
    text = str(err.value)
    assert err.value.key == "trajectory.start" and "\n" not in text
    assert "trajectory.goal: required key is missing" in text
    assert "unknown key 'amplitude'" in text and text.endswith("and 1 more")


def test_table_fields_declare_their_si_units():
    """A field written as a quantity reports its SI unit whatever unit the file used; a
    plain-number field reports the unit its table declares, and a pure number none; the
    report prints parameter values with those units."""
    from trackctl.report.html import _params
    from trackctl.scenarios.registry import lookup
    from trackctl.scenarios.units import SI_UNIT, UNITS

    assert set(SI_UNIT) == set(UNITS)
    planar2 = lookup("plant", "planar2")
    assert planar2.unit_of("payload") == "kg" and planar2.unit_of("I1") == "kg·m²"
    assert planar2.unit_of("friction") == "N·m·s/rad" and planar2.unit_of("kind") is None
    flexible = lookup("plant", "flexible_rp")
    assert flexible.unit_of("density") == "kg/m³" and flexible.unit_of("damping_ratio") is None
    printed = dict(_params(flexible(payload="200 g", length="110 cm")))
    assert printed["payload"] == "0.2 kg" and printed["length"] == "1.1 m"
    assert printed["density"] == "2730 kg/m³" and printed["damping_ratio"] == "0"


def test_a_scenarios_error_bound_ends_a_run_whose_error_passes_it():
    """``error_bound`` reaches the loop: planar2-ctc's PD for 1 s is ok as written and, with a
    bound below its own peak error, unstable one period after the first period past it (the
    peak comes from the unbounded run's trace, 1e-12 s)."""
    import numpy as np

    from helpers import run_by_name

    def pd(*extra):
        scenario = scenarios.load_named(
            "planar2-ctc", ["duration=1", "metrics.final_window=0.5", *extra]
        )
        kept = {"pd": scenario.controllers["pd"]}
        return run_by_name(scenario.model_copy(update={"controllers": kept}))["pd"]

    free = pd()
    assert free.status() == "ok"
    trace = free.trace()
    error = np.abs(trace.reference - trace.output[:, :2]).max(axis=1)
    bound = 0.5 * float(error.max())
    k = int(np.argmax(error > bound))
    lost = pd(f"error_bound={bound!r}")
    assert lost.status() == "unstable"
    assert lost.trace().diverged_at == pytest.approx((k + 1) * 1e-3, abs=1e-12)
