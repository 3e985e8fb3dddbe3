"""The results store: exact round trips and all-or-nothing recording."""

import json

import numpy as np
import pandas as pd
import pytest

from trackctl import store
from trackctl.scenarios import load_named, run


@pytest.fixture(scope="module")
def result():
    return run(load_named("planar2-ctc", ["duration=1.0", "controllers.pd.kp=[1e9,1e9]"]), seed=5)


def test_run_round_trips_exactly(tmp_path, result):
    ctc = next(r for r in result.runs if r.name == "ctc")
    with store.open(tmp_path / "results.duckdb") as db:
        run_id = db.record(result.scenario, result.seed, ctc)
        runs = db.runs()
        row = runs.iloc[0]
        assert len(runs) == 1 and row.run_id == run_id
        assert (row.scenario, row.controller, row.seed, row.status) == (
            "planar2-ctc",
            "ctc",
            5,
            "ok",
        )
        assert db.config(run_id) == result.scenario.resolved
        assert json.loads(row.config) == result.scenario.resolved
        assert row.config_hash == store.config_hash(result.scenario.resolved)
        assert row.version and row.git_revision and row.wall_time > 0 and pd.isna(row.diverged_at)
        m = db.metrics(run_id)
        composite = m[m.channel == "all"].set_index("key").value.to_dict()
        assert composite == ctc.metrics.composite, "float values round-trip bit for bit"
        per = m[m.channel == "q2"].set_index("key").value.to_dict()
        assert per["rms"] == ctc.metrics.per_channel["error"]["rms"][1]
        tau1 = m[m.channel == "tau1"].set_index("key").value.to_dict()
        assert tau1["control_rms"] == ctc.metrics.per_channel["command"]["control_rms"][0]
        pd.testing.assert_frame_equal(db.trace(run_id), ctc.trace.to_pandas())


def test_unstable_run_is_recorded_with_its_divergence_time(tmp_path, result):
    pd_run = next(r for r in result.runs if r.name == "pd")
    assert pd_run.status == "unstable"
    with store.open(tmp_path / "r.duckdb") as db:
        run_id = db.record(result.scenario, result.seed, pd_run)
        row = db.runs().iloc[0]
        assert row.status == "unstable" and np.isclose(row.diverged_at, pd_run.trace.diverged_at)
        assert db.metrics(run_id).empty


def test_a_failing_record_leaves_nothing(tmp_path, result, monkeypatch):
    ctc = next(r for r in result.runs if r.name == "ctc")
    with store.open(tmp_path / "r.duckdb") as db:
        db.record(result.scenario, result.seed, ctc)
        recorded = len(db.metrics())
        duplicate = [("rms", "all", 1.0), ("rms", "all", 2.0)]  # violates the primary key
        monkeypatch.setattr(store, "metric_rows", lambda run: duplicate)
        with pytest.raises(Exception, match="(?i)constraint|duplicate"):
            db.record(result.scenario, result.seed, ctc)
        assert len(db.runs()) == 1, "the failed run left no row"
        assert len(db.metrics()) == recorded, "nor any metric"
        assert len(list(db.traces_dir.glob("*.parquet"))) == 1, "nor a trace file"
