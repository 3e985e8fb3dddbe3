"""``trackctl reproduce``: outputs, claims, and failures that are reported, not raised."""

from pathlib import Path

import duckdb
import pytest
from typer.testing import CliRunner

import trackctl.reproduce as reproduce_module
from trackctl import scenarios
from trackctl.cli import app
from trackctl.errors import ScenarioError
from trackctl.scenarios.published import Claim
from trackctl.verdicts import judge

runner = CliRunner()


def short_scenario(tmp_path: Path, extra: str = "") -> Path:
    """planar2-ctc shortened to 1 s, without its own claims and sensitivity tables (they
    start at its ``[published]`` table), with optional extra TOML appended."""
    text = (
        scenarios.find("planar2-ctc")
        .read_text()
        .split("\n[published]\n", 1)[0]
        .replace('duration = "10 s"', 'duration = "1 s"')
        .replace('final_window = "2 s"', 'final_window = "1 s"')
    )
    assert "[[sensitivity]]" not in text
    path = tmp_path / "planar2-ctc.toml"
    path.write_text(text + extra)
    return path


def test_reproduce_writes_report_store_and_traces(tmp_path):
    """The issue's check: one runs row per controller, Parquet traces, a report."""
    out = tmp_path / "out"
    result = runner.invoke(app, ["reproduce", str(short_scenario(tmp_path)), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert str(out / "report.html") in result.stdout
    con = duckdb.connect(str(out / "results.duckdb"), read_only=True)
    rows = con.execute("SELECT controller, status FROM runs ORDER BY controller").fetchall()
    assert rows == [("ctc", "ok"), ("pd", "ok"), ("pid", "ok")]
    assert len(list((out / "traces").glob("*.parquet"))) == 3
    html = (out / "report.html").read_text()
    for heading in (
        "Summary",
        "Study: planar2-ctc",
        "Setup simulated",
        "Assumptions",
        "Measured vs published",
    ):
        assert heading in html
    assert html.count("data:image/png;base64,") == 3


CLAIMS = """
[published]
source = "made up for the test"
[published.values.ctc]
rms = 0.5
[[published.claims]]
text = "CTC beats PD on rms by at least 50 %"
metric = "rms"
better = "ctc"
worse = "pd"
by_at_least = 0.5
[[published.claims]]
text = "PD beats CTC on rms"
metric = "rms"
better = "pd"
worse = "ctc"
[[published.claims]]
text = "PID goes unstable"
kind = "unstable"
better = "pid"
"""


def test_claims_are_judged_and_shown(tmp_path):
    studies, report = reproduce_module.reproduce(
        [str(short_scenario(tmp_path, CLAIMS))], tmp_path / "o"
    )
    verdicts = {c.claim.text: c.stated for c in studies[0].comparisons}
    assert verdicts["CTC beats PD on rms by at least 50 %"].holds is True
    assert verdicts["PD beats CTC on rms"].holds is False
    assert verdicts["PID goes unstable"].holds is False
    html = report.read_text()
    assert "1 hold" in html and "2 do not hold" in html and "published 0.5" in html


def test_a_failing_run_is_reported_and_the_others_are_kept(tmp_path, monkeypatch):
    real = reproduce_module.run_plan

    def flaky(plan, seed, controllers=None, on_run=None, size=None):
        if controllers == ["pid"]:
            raise RuntimeError("solver blew up")
        return real(plan, seed, controllers, on_run, size)

    monkeypatch.setattr(reproduce_module, "run_plan", flaky)
    out = tmp_path / "out"
    result = runner.invoke(app, ["reproduce", str(short_scenario(tmp_path)), "--out", str(out)])
    assert result.exit_code == 1
    assert "pid failed: RuntimeError: solver blew up" in result.stderr
    assert "Traceback" not in result.output
    con = duckdb.connect(str(out / "results.duckdb"), read_only=True)
    assert sorted(r[0] for r in con.execute("SELECT controller FROM runs").fetchall()) == [
        "ctc",
        "pd",
    ]
    assert "solver blew up" in (out / "report.html").read_text()


def test_a_broken_scenario_is_reported_and_the_next_still_runs(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text('name = "broken"\n')
    studies, report = reproduce_module.reproduce(
        [str(bad), str(short_scenario(tmp_path))], tmp_path / "o"
    )
    assert studies[0].failures and "could not be built" in studies[0].failures[0]
    assert len(studies[1].results) == 3
    assert "broken could not be built" in report.read_text()


def test_without_names_reproduce_covers_the_paper_scenarios(monkeypatch):
    """The default set is exactly the bundled scenarios with a study; with none, a clear error."""
    papers = reproduce_module.paper_scenarios()
    assert papers == [n for n in scenarios.bundled() if scenarios.load_named(n).study]
    monkeypatch.setattr(reproduce_module, "paper_scenarios", lambda: [])
    result = runner.invoke(app, ["reproduce"])
    assert result.exit_code == 2 and "no paper scenario has landed yet" in result.stderr


def test_judge_unstable_and_missing():
    """A diverged run's error is unbounded: the worse side alone diverged, a lower claim
    holds (by any margin); the better side alone, it fails; both, or a missing run, no
    verdict; a within claim with one side diverged fails."""
    claim = Claim(text="x", kind="lower", metric="rms", better="a", worse="b")
    assert judge(claim, {"a": "ok"}, {"a": {"rms": 1.0}}).holds is None
    worse_diverged = ({"a": "ok", "b": "unstable"}, {"a": {"rms": 1.0}, "b": None})
    better_diverged = ({"a": "unstable", "b": "ok"}, {"a": None, "b": {"rms": 9.0}})
    verdict = judge(claim, *worse_diverged)
    assert verdict.holds is True and verdict.measured == (1.0, None)
    assert "b diverged" in verdict.detail
    assert judge(claim.model_copy(update={"by_at_least": 0.99}), *worse_diverged).holds is True
    assert judge(claim, *better_diverged).holds is False
    both = judge(claim, {"a": "unstable", "b": "unstable"}, {"a": None, "b": None})
    assert both.holds is None and "both" in both.detail
    within = Claim(text="w", kind="within", metric="rms", better="a", worse="b", tolerance=0.1)
    assert judge(within, *worse_diverged).holds is False
    assert judge(within, *better_diverged).holds is False
    stable = Claim(text="y", kind="stable", better="a")
    assert judge(stable, {"a": "ok"}, {}).holds is True


def test_published_block_rejects_unknown_keys(tmp_path):
    path = short_scenario(tmp_path, "\n[published]\nsourse = 'typo'\n")
    with pytest.raises(ScenarioError, match="published.sourse"):
        scenarios.load(path)


SENSITIVITY = """
[[sensitivity]]
key = "plant.payload"
scale = [0.5, 2.0]
reason = "for the test"
"""


def _store_rows(folder: Path) -> tuple[list, list, list]:
    con = duckdb.connect(str(folder / "results.duckdb"), read_only=True)
    runs = con.execute(
        "SELECT scenario, controller, seed, status, diverged_at FROM runs "
        "ORDER BY scenario, controller, seed, run_id"
    ).fetchall()
    metrics = con.execute(
        "SELECT r.scenario, r.controller, m.key, m.channel, m.value FROM metrics m "
        "JOIN runs r USING (run_id) ORDER BY 1, 2, 3, 4, 5"
    ).fetchall()
    links = con.execute(
        "SELECT study, kind, key, value, seed FROM study_runs ORDER BY 1, 2, 3, 4, 5"
    ).fetchall()
    return runs, metrics, links


def test_workers_record_and_judge_what_one_process_does(tmp_path):
    """``jobs=2``: every run, metric and study link of ``jobs=1``, the studies in the order
    given, the same verdicts, and no worker's store file left behind."""
    first = short_scenario(tmp_path, CLAIMS + SENSITIVITY)
    second = tmp_path / "second.toml"
    second.write_text(first.read_text().replace('name = "planar2-ctc"', 'name = "second"', 1))
    names = [str(second), str(first)]
    serial, _ = reproduce_module.reproduce(names, tmp_path / "one")
    parallel, report = reproduce_module.reproduce(names, tmp_path / "two", jobs=2)
    assert [s.name for s in parallel] == ["second", "planar2-ctc"]
    for a, b in zip(serial, parallel, strict=True):
        assert [c.stated.holds for c in a.comparisons] == [c.stated.holds for c in b.comparisons]
        assert [[v.verdict.holds for v in c.sensitivity] for c in a.comparisons] == [
            [v.verdict.holds for v in c.sensitivity] for c in b.comparisons
        ]
    runs, metrics, links = _store_rows(tmp_path / "two")
    assert (runs, metrics, links) == _store_rows(tmp_path / "one")
    assert len(runs) == 2 * 3 * 3 and len(links) == 2 * 3 * 2
    assert not list((tmp_path / "two").glob(".part-*"))
    assert len(list((tmp_path / "two" / "traces").glob("*.parquet"))) == 6
    assert "Study: second" in report.read_text()
    _, alone = scenarios.run(scenarios.load(first))
    for result, own in zip(serial[1].results, alone, strict=True):
        for key, value in own.metrics_of().items():
            assert result.metrics_of()[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_stated_seed_and_sensitivity_runs_share_one_compiled_loop(tmp_path, monkeypatch):
    """With sensitivity runs to follow, each controller's stated run is padded to the
    sensitivity chunk and recorded like it: one loop per controller is traced, not two."""
    traced = []
    real = reproduce_module.batch.loop_indices

    def counting(inputs, key, timing, metrics, record=False):
        traced.append(record)
        return real(inputs, key, timing, metrics, record)

    monkeypatch.setattr(reproduce_module.batch, "loop_indices", counting)
    path = short_scenario(tmp_path, SENSITIVITY)
    # a duration of its own: no loop compiled by another test can be reused
    text = path.read_text().replace('duration = "1 s"', 'duration = "0.9 s"')
    path.write_text(text.replace('final_window = "1 s"', 'final_window = "0.5 s"'))
    reproduce_module.reproduce([str(path)], tmp_path / "o")
    assert traced == [True, True, True]
