"""Tracking indices against analytic values."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from trackctl.metrics import chattering, error_metrics

T = np.arange(0, 10, 1e-3)


def test_sine_indices_are_analytic():
    """e = A sin(2π t) sampled at 1 kHz over whole periods: rms A/√2, max A, std A/√2
    (rtol 1e-6) and mean 2A/π (rtol 1e-5: |sin| has a kink at its zeros, so the sampled mean
    errs by O(h²)·ω² ≈ 3e-6 relative)."""
    a = np.array([0.2, 0.05])
    e = a * np.sin(2 * np.pi * T[:, None])
    m = error_metrics(T, e, np.ones((len(T), 2)), final_window=2.0)
    pc = m.per_channel["error"]
    np.testing.assert_allclose(pc["rms"], a / np.sqrt(2), rtol=1e-6)
    np.testing.assert_allclose(pc["max"], a, rtol=1e-6)
    np.testing.assert_allclose(pc["mean"], 2 * a / np.pi, rtol=1e-5)
    np.testing.assert_allclose(pc["std"], a / np.sqrt(2), rtol=1e-6)
    np.testing.assert_allclose(m.composite["rms"], np.sqrt(np.sum(a**2) / 2), rtol=1e-6)


def test_final_max_uses_last_window_only():
    e = np.where(T < 5, 1.0, 0.01)[:, None]
    m = error_metrics(T, e, np.ones((len(T), 1)), final_window=2.0)
    assert m.composite["max"] == 1.0
    assert m.composite["final_max"] == 0.01


def test_chattering_index():
    """u alternating ±1: Δu = ±2 every sample, L2[Δu]/L2[u] = 2; constant u: 0."""
    u = np.where(np.arange(1000) % 2 == 0, 1.0, -1.0)[:, None]
    np.testing.assert_allclose(chattering(u), [2.0], rtol=1e-12)
    np.testing.assert_allclose(chattering(np.full((100, 1), 3.0)), [0.0])


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, (200, 3), elements=st.floats(-10, 10)))
def test_composite_rms_is_root_sum_square_of_channels(e):
    m = error_metrics(np.arange(200) * 1e-3, e, np.ones((200, 3)), final_window=0.05)
    rss = np.sqrt(np.sum(np.square(m.per_channel["error"]["rms"])))
    np.testing.assert_allclose(m.composite["rms"], rss, rtol=1e-10, atol=1e-12)
    assert m.composite["max"] >= max(m.per_channel["error"]["max"]) - 1e-12
