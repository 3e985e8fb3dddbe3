"""Time-delay control (001 eq. 6) and dynamic feedforward on the two-link arm of planar2-ctc
(true payload 1.2 kg, model 1.0 kg, vertical plane)."""

import json

import numpy as np
import pytest

from helpers import run_by_name
from trackctl.scenarios import build, load_named

FULL_GAIN = "[[9.42, 4.01], [4.01, 1.97]]"
"""M̄ ≈ M(q(0)) of the nominal model (kg·m²)."""


def rms_of(overrides, name):
    """Status and RMS of controller ``name`` alone on planar2-ctc for 2 s (the scenario's
    other controllers are not run: each would compile its own loop)."""
    scenario = load_named("planar2-ctc", ["duration=2", *overrides])
    kept = {name: scenario.controllers[name]}
    r = run_by_name(scenario.model_copy(update={"controllers": kept}))[name]
    metrics = r.metrics_of()
    return r.status(), (None if metrics is None else metrics["rms"])


def tdc(gain, ts="1 ms"):
    return [
        f'sample_time="{ts}"',
        f'plant_step="{ts}"',
        f'controllers.tdc={{kind="tdc", gain={gain}, kp=400.0, kv=40.0}}',
    ]


def test_tdc_error_is_first_order_in_the_delay_and_absorbs_the_payload_error():
    """ε of 001 eq. 7 is O(L): halving Ts halves the RMS error (ratio 2 ± 0.2). The delay
    estimate absorbs the 20 % payload error that computed torque's model carries: TDC's RMS
    is below a fifth of CTC's with the same injected dynamics (Kp = 400, Kv = 40)."""
    _, coarse = rms_of(tdc(FULL_GAIN, "1 ms"), "tdc")
    _, fine = rms_of(tdc(FULL_GAIN, "0.5 ms"), "tdc")
    assert coarse / fine == pytest.approx(2.0, abs=0.2)
    _, ctc = rms_of(tdc(FULL_GAIN), "ctc")
    assert coarse < 0.2 * ctc


def test_tdc_stability_and_the_gain_condition_of_eq_8():
    """Eq. 8 read as the spectral radius ρ(I − M⁻¹M̄) (its M̄^½-weighted norm,
    trackctl.identification.tdc_stability), with M at q(0): the full M̄ ≈ M meets it
    (ρ ≈ 0) and is stable; diag(3.0, 0.8) breaks it (ρ ≈ 4.24) and diverges; diag(1.0, 0.3)
    meets it (ρ ≈ 0.94; tolerances 0.01) and is stable, although its plain 2-norm is 1.6 > 1
    (M⁻¹M̄ is not normal): the 2-norm reading would wrongly call it a violation."""
    from trackctl.identification import tdc_stability

    model = build(load_named("planar2-ctc")).nominal
    m = np.asarray(model.mass_matrix(np.zeros(2)))
    cases = ((FULL_GAIN, "ok", 0.0), ("[3.0, 0.8]", "unstable", 4.24), ("[1.0, 0.3]", "ok", 0.94))
    for gain, expected, radius_expected in cases:
        g = np.asarray(json.loads(gain))
        g = g if g.ndim == 2 else np.diag(g)
        radius = float(tdc_stability.spectral_radius(m[None], g)[0])
        step = np.eye(2) - np.linalg.solve(m, g)
        assert radius == pytest.approx(np.abs(np.linalg.eigvals(step)).max(), rel=1e-9)
        assert radius == pytest.approx(radius_expected, abs=0.01)
        assert (radius < 1.0) == (expected == "ok")
        assert rms_of(tdc(gain), "tdc")[0] == expected
    assert np.linalg.norm(np.eye(2) - np.linalg.solve(m, np.diag([1.0, 0.3])), 2) > 1.0


def test_feedforward_is_exact_on_a_matched_model():
    """With the true payload in the model, the Newton–Euler feedforward alone tracks: RMS
    under 1e-3 rad (zero-order hold only), against PD's 0.19 with the same feedback gains."""
    ff = 'controllers.ff={kind="feedforward", kp=[2500.0, 800.0], kv=[150.0, 50.0]}'
    status, matched = rms_of(["nominal.payload=1.2", ff], "ff")
    _, pd = rms_of(["nominal.payload=1.2"], "pd")
    assert status == "ok" and matched < 1e-3 and pd > 0.1
    _, mismatched = rms_of([ff], "ff")
    assert matched < mismatched < pd


def test_held_torque_applied_takes_the_tightest_drive_saturation():
    """``held_torque = "applied"`` gives the TDC its scenario's saturation limit per joint,
    the tightest of the chain's stages (exact); ``"commanded"`` none; a chain without
    saturation, or with another stage after the clip, is one error naming the key."""
    from trackctl.errors import ScenarioError

    def built(*actuator, held="applied"):
        overrides = [
            *actuator,
            f'controllers.tdc={{kind="tdc", gain={FULL_GAIN}, kp=400.0, kv=40.0, '
            f'held_torque="{held}"}}',
        ]
        return build(load_named("planar2-ctc", overrides)).controllers["tdc"]

    drive = 'actuator.drive={kind="saturation", limit=[30.0, 10.0]}'
    tight = 'actuator.tight={kind="saturation", limit=[50.0, 4.0]}'
    np.testing.assert_array_equal(built(drive, tight).torque_limit, [30.0, 4.0])
    assert built(drive, held="commanded").torque_limit is None
    for actuator in ([], [drive, 'actuator.rate={kind="rate_limit", rate=1000.0}']):
        with pytest.raises(ScenarioError, match="controllers.tdc.*held_torque.*saturation"):
            built(*actuator)
