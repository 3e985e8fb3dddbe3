"""The numpy reference loop of the benchmark computes what the jitted loop computes."""

import numpy as np

from trackctl.bench import numpy_ctc_loop
from trackctl.scenarios import load_named, run


def test_numpy_anchor_matches_jitted_loop():
    """Same states over 1 s of planar2-ctc (rtol/atol 1e-9: only round-off differs)."""
    scenario = load_named("planar2-ctc", ["duration=1.0"])
    jitted = next(r for r in run(scenario).runs if r.name == "ctc").trace.state
    np.testing.assert_allclose(numpy_ctc_loop(scenario), jitted, rtol=1e-9, atol=1e-9)
