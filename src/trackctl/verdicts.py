"""Whether a paper's published comparisons hold in our runs, and what each verdict hangs on.

A ``lower`` claim holds when ``metric[better] < metric[worse]`` (and, with ``by_at_least``,
when the relative improvement ``1 − better/worse`` reaches it); a ``below`` claim when
``metric[better] < bound``; ``unstable`` / ``stable`` claims when the named controller's run
ends with that status. A diverged run's error counts as unbounded: a ``lower`` claim whose
worse side alone diverged holds, one whose better side alone diverged fails, and a
``within`` claim with one side diverged fails. A claim that cannot be judged (a named
controller missing, both sides diverged, a metric missing) is ``None``, with why.

A ``Comparison`` gathers one claim's verdicts: at the scenario's stated values, on each of
several run seeds (``holds_on_seeds``, for a stochastic scenario), and at each value of each
sensitivity key (one key at a time, the others as stated), so a reader sees whether the
verdict is a property of the controllers or of one assumption. A verdict won with more effort
than the paper's actuators could give is flagged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from trackctl.scenarios.published import Claim, Effort

Metrics = dict[str, float] | None
"""One run's scalar indices (None: the run diverged)."""


@dataclass(frozen=True)
class Verdict:
    """Whether a claim holds in the measured runs.

    Attributes
    ----------
    claim : Claim
    holds : bool or None
        None when it cannot be judged (a named controller is missing, both sides of a
        comparison diverged, a ``below`` claim's controller diverged).
    detail : str
        The measured numbers behind the verdict, e.g. "rms 0.012 vs 0.017: 29 % lower".
    measured : tuple of float or None
        The compared values (better, worse), or (value, bound) for a ``below`` claim.
    why : str
        Why it cannot be judged (empty when it can).
    """

    claim: Claim
    holds: bool | None
    detail: str
    measured: tuple[float | None, float | None] | None = None
    why: str = ""

    @property
    def word(self) -> str:
        """``"holds"``, ``"fails"`` or ``"unjudged"``."""
        return {True: "holds", False: "fails", None: "unjudged"}[self.holds]


def _unjudged(claim: Claim, why: str) -> Verdict:
    return Verdict(claim, None, why, None, why)


def judge(claim: Claim, status: dict[str, str], metrics: dict[str, Metrics]) -> Verdict:
    """Judge one claim against each controller's status and composite metrics."""
    if claim.better not in status:
        return _unjudged(claim, f"controller {claim.better!r} was not run")
    if claim.kind in ("unstable", "stable"):
        got = status[claim.better]
        return Verdict(
            claim, (got == "unstable") == (claim.kind == "unstable"), f"{claim.better}: {got}"
        )
    assert claim.metric is not None  # the claim's validator requires it
    mb = metrics.get(claim.better)
    if claim.kind == "below":
        assert claim.bound is not None
        if mb is None:
            return _unjudged(claim, f"no {claim.metric} for {claim.better} (unstable)")
        if claim.metric not in mb:
            return _unjudged(claim, f"no index {claim.metric!r} in the runs")
        value = mb[claim.metric]
        return Verdict(
            claim,
            bool(value < claim.bound),
            f"{claim.metric} {value:.4g} ({claim.better}) vs bound {claim.bound:.4g}",
            (value, claim.bound),
        )
    if claim.worse not in status:
        return _unjudged(claim, f"controller {claim.worse!r} was not run")
    mw = metrics.get(claim.worse)
    if mb is None and mw is None:
        return _unjudged(claim, f"both {claim.better} and {claim.worse} diverged")
    if mb is None or mw is None:
        return _one_side_diverged(claim, mb, mw)
    if claim.metric not in mb or claim.metric not in mw:
        return _unjudged(claim, f"no index {claim.metric!r} in the runs")
    b, w = mb[claim.metric], mw[claim.metric]
    if claim.kind == "within":
        assert claim.tolerance is not None
        change = b / w - 1.0 if w != 0 else float("nan")
        return Verdict(
            claim,
            bool(abs(change) <= claim.tolerance),
            f"{claim.metric} {b:.4g} ({claim.better}) vs {w:.4g} ({claim.worse}): "
            f"{100 * change:+.1f} % (claimed within ±{100 * claim.tolerance:.0f} %)",
            (b, w),
        )
    improvement = 1.0 - b / w if w != 0 else float("nan")
    holds = b < w and (claim.by_at_least is None or improvement >= claim.by_at_least)
    margin = (
        "" if claim.by_at_least is None else f" (claimed at least {100 * claim.by_at_least:.0f} %)"
    )
    return Verdict(
        claim,
        bool(holds),
        f"{claim.metric} {b:.4g} ({claim.better}) vs {w:.4g} ({claim.worse}): "
        f"{100 * improvement:+.1f} % lower{margin}",
        (b, w),
    )


@dataclass(frozen=True)
class SensitivityVerdict:
    """A claim's verdict with one sensitivity key set to one value."""

    key: str
    value: Any
    verdict: Verdict
    effort: str = ""


@dataclass
class Comparison:
    """One published claim: its verdict at the stated values, on each seed, and across every
    sensitivity value; and whether the winner needs more effort than the paper's actuators
    could give.

    Attributes
    ----------
    claim : Claim
    stated : Verdict
        At the scenario's own values and seed.
    published : dict
        The paper's value of the claim's metric for each controller it names, where printed.
    seeds : list of Verdict
        One per run seed (``reproduce --seeds N``); empty when only the scenario's seed ran.
    sensitivity : list of SensitivityVerdict
    effort : str
        Empty, or why the winner's effort is beyond the paper's actuators.
    seed_effort : list of str
        ``effort`` on each run seed, in the order of ``seeds``.
    """

    claim: Claim
    stated: Verdict
    published: dict[str, Any] = field(default_factory=dict)
    seeds: list[Verdict] = field(default_factory=list)
    sensitivity: list[SensitivityVerdict] = field(default_factory=list)
    effort: str = ""
    seed_effort: list[str] = field(default_factory=list)

    @property
    def holds_on_seeds(self) -> str | None:
        """``"k/N"``: the seeds on which it holds, of those run; None with one seed."""
        if not self.seeds:
            return None
        return f"{sum(v.holds is True for v in self.seeds)}/{len(self.seeds)}"

    @property
    def effort_over_limit_on_seeds(self) -> str | None:
        """``"k/N"``: the seeds on which the winner drove the plant beyond the paper's
        actuators, of those run; None with one seed.
        """
        if not self.seeds:
            return None
        return f"{sum(bool(e) for e in self.seed_effort)}/{len(self.seeds)}"

    def to_json(self) -> dict[str, Any]:
        """The comparison as ``trackctl reproduce --json`` prints it."""
        c = self.claim
        out: dict[str, Any] = {
            "text": c.text,
            "kind": c.kind,
            "metric": c.metric,
            "better": c.better,
            "worse": c.worse,
            "published": self.published,
            "measured": _finite_pair(self.stated.measured),
            "verdict": self.stated.word,
            "holds_on_seeds": self.holds_on_seeds,
            "effort_over_limit_on_seeds": self.effort_over_limit_on_seeds,
            "sensitivity": [
                {
                    "key": s.key,
                    "value": s.value,
                    "verdict": s.verdict.word,
                    "measured": _finite_pair(s.verdict.measured),
                    **({"effort": s.effort} if s.effort else {}),
                }
                for s in self.sensitivity
            ],
        }
        if self.stated.why:
            out["why"] = self.stated.why
        if self.effort:
            out["effort"] = self.effort
        return out


def _one_side_diverged(claim: Claim, mb: Metrics, mw: Metrics) -> Verdict:
    """A ``lower`` or ``within`` claim where exactly one side diverged: the diverged run's
    error is unbounded, so a ``lower`` claim holds when it is the worse side and fails when
    it is the better one, and a ``within`` claim fails.
    """
    ok, diverged = (claim.better, claim.worse) if mw is None else (claim.worse, claim.better)
    values = mb if mw is None else mw
    assert values is not None
    if claim.metric not in values:
        return _unjudged(claim, f"no index {claim.metric!r} in the runs")
    value = values[claim.metric]
    holds = claim.kind != "within" and mw is None
    measured = (value, None) if mw is None else (None, value)
    return Verdict(
        claim, holds, f"{claim.metric} {value:.4g} ({ok}) vs {diverged} diverged", measured
    )


def _finite_pair(pair: tuple[float | None, float | None] | None) -> list[float | None] | None:
    if pair is None:
        return None
    return [None if v is None or not np.isfinite(v) else float(v) for v in pair]


def effort_flag(
    claim: Claim,
    verdict: Verdict,
    effort: Effort | None,
    peaks: dict[str, list[float] | None],
    units: list[str],
) -> str:
    """Why the comparison's measured winner cannot count as having won, or ``""``: it drove
    the plant with more than the paper's actuators could give (its per-channel
    ``peak_abs_input``, the applied input, above ``effort.limit``). Applied, not commanded:
    where the scenario's actuator chain already clips at the actuators' authority, what a
    controller asked for beyond it never reached the plant, and its win is within the limit.

    The winner is ``claim.better`` where the claim holds and ``claim.worse`` where it fails,
    so a failed claim won by an over-limit baseline is flagged as much as a held one.
    Unjudged verdicts and ``within`` claims (two controllers alike) have no winner.
    """
    if effort is None or verdict.holds is None or claim.kind == "within":
        return ""
    winner = claim.better if verdict.holds else claim.worse
    if winner is None:
        return ""
    peak = peaks.get(winner)
    if peak is None:
        return ""
    limit = np.broadcast_to(np.asarray(effort.limit, dtype=float), (len(peak),))
    over = [i for i, (p, lim) in enumerate(zip(peak, limit, strict=True)) if p > lim]
    if not over:
        return ""
    parts = [
        f"input {i}: {peak[i]:.4g} {units[i] if i < len(units) else ''} (limit {limit[i]:.4g})"
        for i in over
    ]
    source = f"; {effort.source}" if effort.source else ""
    return f"{winner} needs more than the paper's actuators give: {', '.join(parts)}{source}"


def published_values(claim: Claim, values: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The paper's printed values of the claim's metric for the controllers it names."""
    if claim.metric is None:
        return {}
    names = [claim.better] + ([claim.worse] if claim.worse else [])
    return {
        name: values[name][claim.metric]
        for name in names
        if name in values and claim.metric in values[name]
    }


def tally(comparisons: list[Comparison]) -> dict[str, int]:
    """``{"hold", "fail", "unjudged"}`` counts of the stated verdicts."""
    words = [c.stated.word for c in comparisons]
    return {
        "hold": words.count("holds"),
        "fail": words.count("fails"),
        "unjudged": words.count("unjudged"),
    }
