"""The results store: exact round trips and all-or-nothing recording."""

import json

import numpy as np
import pandas as pd
import pytest

from trackctl import store
from trackctl.scenarios import load_named, run


@pytest.fixture(scope="module")
def result():
    scenario = load_named(
        "planar2-ctc", ["duration=1.0", "metrics.final_window=0.5", "controllers.pd.kp=[1e9,1e9]"]
    )
    _, results = run(scenario, seed=5)
    return scenario, {r.controller: r for r in results}


def test_run_round_trips_exactly(tmp_path, result):
    scenario, runs = result
    ctc = runs["ctc"]
    with store.open(tmp_path / "results.duckdb") as db:
        run_id = db.record(scenario, ctc)
        runs = db.runs()
        row = runs.iloc[0]
        assert len(runs) == 1 and row.run_id == run_id
        assert (row.scenario, row.controller, row.seed, row.status) == (
            "planar2-ctc",
            "ctc",
            5,
            "ok",
        )
        assert db.config(run_id) == scenario.resolved
        assert json.loads(row.config) == scenario.resolved
        assert row.config_hash == store.config_hash(scenario.resolved)
        assert row.version and row.git_revision and row.wall_time > 0 and pd.isna(row.diverged_at)
        m = db.metrics(run_id)
        composite = m[m.channel == "all"].set_index("key").value.to_dict()
        assert composite == ctc.metrics_of(), "float values round-trip bit for bit"
        per = m[m.channel == "q2"].set_index("key").value.to_dict()
        assert per["rms"] == ctc.per_channel_of()["error"]["rms"][1]
        tau1 = m[m.channel == "tau1"].set_index("key").value.to_dict()
        assert tau1["control_rms"] == ctc.per_channel_of()["command"]["control_rms"][0]
        pd.testing.assert_frame_equal(db.trace(run_id), ctc.trace().to_pandas())


def test_unstable_run_is_recorded_with_its_divergence_time(tmp_path, result):
    scenario, runs = result
    pd_run = runs["pd"]
    assert pd_run.status() == "unstable"
    with store.open(tmp_path / "r.duckdb") as db:
        run_id = db.record(scenario, pd_run)
        row = db.runs().iloc[0]
        assert row.status == "unstable" and np.isclose(row.diverged_at, pd_run.diverged())
        assert db.metrics(run_id).empty


def test_a_failing_record_leaves_nothing(tmp_path, result, monkeypatch):
    scenario, runs = result
    ctc = runs["ctc"]
    with store.open(tmp_path / "r.duckdb") as db:
        db.record(scenario, ctc)
        recorded = len(db.metrics())
        duplicate = [("rms", "all", 1.0), ("rms", "all", 2.0)]  # violates the primary key
        monkeypatch.setattr(store, "metric_rows", lambda result, i: duplicate)
        with pytest.raises(Exception, match="(?i)constraint|duplicate"):
            db.record(scenario, ctc)
        assert len(db.runs()) == 1, "the failed run left no row"
        assert len(db.metrics()) == recorded, "nor any metric"
        assert len(list(db.traces_dir.glob("*.parquet"))) == 1, "nor a trace file"


def test_absorb_moves_every_row_of_a_part_and_removes_it(tmp_path, result):
    """A worker's store file beside the main one: its runs, metrics and study links move in,
    trace included, and the file is gone; the main store's own rows stay."""
    scenario, runs = result
    with store.open(tmp_path / ".part-x.duckdb") as part:
        moved = part.record(scenario, runs["ctc"])
        part.link("planar2-ctc", "seed", "seed", 0, 5, moved)
        expected = (part.runs(), part.metrics(moved))
    with store.open(tmp_path / "results.duckdb") as db:
        kept = db.record(scenario, runs["pd"])
        db.absorb(tmp_path / ".part-x.duckdb")
        assert set(db.runs().run_id) == {kept, moved}
        pd.testing.assert_frame_equal(
            db.runs().set_index("run_id").loc[[moved]].reset_index(), expected[0]
        )
        pd.testing.assert_frame_equal(db.metrics(moved), expected[1])
        assert db.connection.execute("SELECT run_id FROM study_runs").fetchall() == [(moved,)]
        pd.testing.assert_frame_equal(db.trace(moved), runs["ctc"].trace().to_pandas())
    assert not (tmp_path / ".part-x.duckdb").exists()
