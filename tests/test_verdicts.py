"""Verdicts that survive their assumptions: sensitivity runs, seeds, effort flags, retuning,
the ``reproduce --json`` schema and the bad input it refuses before any run."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from trackctl import scenarios
from trackctl.cli import app
from trackctl.reproduce import reproduce

runner = CliRunner()


def shortened(tmp_path: Path, name: str, extra: str = "", duration: str = "1 s") -> Path:
    """A bundled scenario cut to ``duration`` (final window with it), with extra TOML."""
    text = scenarios.find(name).read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("duration ="):
            line = f'duration = "{duration}"'
        if line.startswith("final_window ="):
            line = f'final_window = "{duration}"'
        lines.append(line)
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def test_reproduce_json_has_the_verdict_schema(tmp_path):
    """planar2-ctc: two claims, each with its stated verdict, the measured pair and one
    sensitivity verdict per value of each key (4 payloads, 3 frictions)."""
    result = runner.invoke(
        app,
        [
            "reproduce",
            str(shortened(tmp_path, "planar2-ctc")),
            "--out",
            str(tmp_path / "o"),
            "--json",
        ],  # fmt: skip
    )
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert set(out) == {"studies", "summary"} and set(out["summary"]) == {
        "hold",
        "fail",
        "unjudged",
    }
    (study,) = out["studies"]
    assert study["scenario"] == "planar2-ctc" and study["stochastic"] is False
    assert study["seeds"] == 1
    for c in study["comparisons"]:
        assert {"text", "metric", "better", "worse", "published", "measured", "verdict"} <= set(c)
        assert c["verdict"] in ("holds", "fails", "unjudged") and c["holds_on_seeds"] is None
        assert len(c["measured"]) == 2 and all(v > 0 for v in c["measured"])
        keys = [s["key"] for s in c["sensitivity"]]
        assert keys == ["plant.payload"] * 4 + ["plant.friction"] * 3
        assert {"key", "value", "verdict", "measured"} == set(c["sensitivity"][0])
    assert sum(out["summary"].values()) == 2


def test_sensitivity_runs_equal_separate_runs_with_the_override(tmp_path):
    """Each sensitivity value's measured pair equals a separate run with --set KEY=VALUE (the
    vmapped batch against the single recorded run, rtol 1e-9)."""
    path = shortened(tmp_path, "planar2-ctc")
    (study,), _ = reproduce([str(path)], tmp_path / "o")
    comparison = study.comparisons[0]  # ctc below pd on rms
    for s in comparison.sensitivity:
        value = json.dumps(s.value)
        plan = scenarios.build(scenarios.load(path, [f"{s.key}={value}"]))
        from trackctl.core import batch

        single = {
            name: batch.run([plan], name, [plan.seed], record=True).metrics_of()["rms"]
            for name in ("ctc", "pd")
        }
        np.testing.assert_allclose(s.verdict.measured, [single["ctc"], single["pd"]], rtol=1e-9)


def test_seeds_count_the_verdicts_of_a_stochastic_study(tmp_path):
    """planar2-sensing is stochastic (noise, lag): with --seeds 3 each claim says on how many
    of seeds 0, 1, 2 it holds; the runs are recorded with their seeds."""
    claims = """
[published]
[[published.claims]]
text = "CTC below PD"
metric = "rms"
better = "ctc"
worse = "pd"
[[published.claims]]
text = "PD below CTC"
metric = "rms"
better = "pd"
worse = "ctc"
"""
    path = shortened(tmp_path, "planar2-sensing", claims)
    (study,), _ = reproduce([str(path)], tmp_path / "o", seeds=3)
    assert study.stochastic and study.seeds == 3
    first, second = study.comparisons
    assert first.holds_on_seeds == "3/3" and second.holds_on_seeds == "0/3"
    import duckdb

    con = duckdb.connect(str(tmp_path / "o" / "results.duckdb"), read_only=True)
    rows = con.execute("SELECT kind, seed FROM study_runs WHERE kind = 'seed'").fetchall()
    assert sorted({s for _, s in rows}) == [0, 1, 2] and len(rows) == 9


def test_effort_beyond_the_papers_actuators_is_flagged(tmp_path):
    """A claim won by a controller that asks for more than [published.effort] allows is
    flagged beside its verdict."""
    extra = '\n[published.effort]\nlimit = [100.0, 50.0]\nsource = "a made-up motor"\n'
    path = shortened(tmp_path, "planar2-ctc", extra)
    (study,), _ = reproduce([str(path)], tmp_path / "o")
    flagged = study.comparisons[0]
    assert flagged.stated.holds is True
    assert "ctc needs more than the paper's actuators give" in flagged.effort
    assert "a made-up motor" in flagged.effort


def test_effort_flags_the_winner_of_a_failed_claim(tmp_path):
    """The flag marks whoever won: a claim that fails because the other side won with more
    than the paper's actuators give is flagged against that side."""
    extra = (
        "\n[published.effort]\nlimit = [100.0, 50.0]\n"
        '[[published.claims]]\ntext = "PD below CTC"\nmetric = "rms"\n'
        'better = "pd"\nworse = "ctc"\n'
    )
    path = shortened(tmp_path, "planar2-ctc", extra)
    (study,), _ = reproduce([str(path)], tmp_path / "o")
    failed = next(c for c in study.comparisons if c.claim.text == "PD below CTC")
    assert failed.stated.holds is False
    assert failed.effort.startswith("ctc needs more than the paper's actuators give")


def test_effort_is_flagged_on_every_seed_and_sensitivity_value(tmp_path):
    """The effort flag is judged on each seed's and each sensitivity value's runs, not on
    the stated run alone: with a limit no controller meets, every judged verdict is flagged."""
    extra = (
        "\n[published.effort]\nlimit = [1e-3, 1e-3]\n"
        '[[published.claims]]\ntext = "CTC below PD"\nmetric = "rms"\n'
        'better = "ctc"\nworse = "pd"\n'
        '[[sensitivity]]\nkey = "plant.payload"\nvalues = ["1.1 kg"]\nreason = "a test"\n'
    )
    path = shortened(tmp_path, "planar2-sensing", extra, duration="0.3 s")
    (study,), _ = reproduce([str(path)], tmp_path / "o", seeds=2)
    claim = next(c for c in study.comparisons if c.claim.text == "CTC below PD")
    judged = [v.holds is not None for v in claim.seeds]
    assert all(judged) and len(claim.seed_effort) == 2
    assert all("needs more than the paper's actuators give" in e for e in claim.seed_effort)
    assert claim.to_json()["effort_over_limit_on_seeds"] == "2/2"
    (case,) = claim.sensitivity
    assert case.verdict.holds is not None and "needs more than" in case.effort
    assert "needs more than" in claim.to_json()["sensitivity"][0]["effort"]


TUNED_PD = """
name = "tuned-pd"
sample_time = "1 ms"
duration = "0.5 s"
seed = 3
[plant]
kind = "planar2"
payload = "1.2 kg"
gravity = 9.81
[nominal]
payload = "1.0 kg"
[trajectory]
kind = "one_minus_cos"
amplitude = ["30 deg", "45 deg"]
angular_frequency = "1 Hz"
[controllers.pd]
kind = "pd"
kp = [{kp!r}, 800.0]
kd = [{kd!r}, 50.0]
[controllers.pd.tuned]
method = "pso"
budget = 60
objective = "rms"
seed = 3
particles = 10
params = {{ "kp[0]" = [500, 5000], "kd[0]" = [10, 300] }}
[metrics]
final_window = "0.5 s"
"""


def test_retune_reproduces_committed_gains_and_catches_edited_ones(tmp_path):
    """A PD tuned by PSO (60 evaluations) on a 0.5 s run: --retune finds the committed gains
    again; with one committed gain edited it reports the mismatch and exits 1."""
    from trackctl.campaign import tune

    draft = tmp_path / "draft.toml"
    draft.write_text(TUNED_PD.format(kp=2500.0, kd=150.0))
    params = [tune.parse_param("kp[0]=500:5000"), tune.parse_param("kd[0]=10:300")]
    problem = tune.problem_for(str(draft), "pd", params, tune.Objective("rms"), None, ["seed=3"])
    found = tune.tune(problem, "pso", seed=3, iterations=5, particles=10)
    good = tmp_path / "good.toml"
    good.write_text(TUNED_PD.format(kp=found.best["kp[0]"], kd=found.best["kd[0]"]))
    (study,), _ = reproduce([str(good)], tmp_path / "o1", retune=True)
    assert not study.failures, study.failures
    (check,) = study.retune
    assert check.agrees and check.controller == "pd", check
    bad = tmp_path / "bad.toml"
    bad.write_text(TUNED_PD.format(kp=1000.0, kd=found.best["kd[0]"]))
    result = runner.invoke(app, ["reproduce", str(bad), "--out", str(tmp_path / "o2"), "--retune"])
    assert result.exit_code == 1 and "does not reproduce the committed gains" in result.stderr


@pytest.mark.parametrize(
    ("extra", "key", "message"),
    [
        (
            '[[sensitivity]]\nkey = "plant.no_such_key"\nvalues = [1.0]\nreason = "r"\n',
            "sensitivity[0].key",
            "unknown key 'no_such_key'",
        ),
        (
            '[[sensitivity]]\nkey = "plant.payload"\nvalues = []\nreason = "r"\n',
            "sensitivity[0].values",
            "at least 1",
        ),
        (
            '[[sensitivity]]\nkey = "plant.payload"\nvalues = [-1.0]\nreason = "r"\n',
            "sensitivity[0].key",
            "greater than or equal to 0",
        ),
        (
            '[controllers.pd.tuned]\nmethod = "annealing"\nbudget = 10\nparams = {kp = [1, 2]}\n',
            "controllers.pd.tuned.method",
            "'pso' or 'grad'",
        ),
    ],
)
def test_bad_verdict_input_is_one_line_before_any_run(tmp_path, extra, key, message):
    path = tmp_path / "bad.toml"
    text = shortened(tmp_path, "planar2-ctc").read_text().split("[[sensitivity]]")[0]
    path.write_text(text + extra)
    result = runner.invoke(app, ["reproduce", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert key in result.stderr and message in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert not (tmp_path / "o").exists(), "nothing written before the error"


def test_within_claims_judge_a_relative_band():
    """``within``: holds when |better / worse − 1| ≤ tolerance, fails outside, either side."""
    from trackctl.scenarios.published import Claim
    from trackctl.verdicts import judge

    claim = Claim(
        text="same level",
        kind="within",
        metric="chattering",
        better="a",
        worse="b",
        tolerance=0.1,
    )
    status = {"a": "ok", "b": "ok"}
    for value, holds in [(1.09, True), (0.91, True), (1.11, False), (0.89, False)]:
        verdict = judge(claim, status, {"a": {"chattering": value}, "b": {"chattering": 1.0}})
        assert verdict.holds is holds, value
    assert (
        "+9.0 %"
        in judge(claim, status, {"a": {"chattering": 1.09}, "b": {"chattering": 1.0}}).detail
    )
    with pytest.raises(ValueError, match="tolerance"):
        Claim(text="x", kind="within", metric="chattering", better="a", worse="b")
