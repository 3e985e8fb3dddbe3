"""The campaign page: one self-contained HTML file with the statistics and distributions.

For every composite index: the per-controller statistics (``trackctl.campaign.summary``), a
box plot of its distribution per controller, and, for each numeric value the campaign
varies (a drawn payload, a grid of frictions), the index of every run against that value.
"""

from __future__ import annotations

import base64
import io
import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import jinja2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import trackctl  # noqa: E402
from trackctl.campaign.spec import Campaign  # noqa: E402
from trackctl.campaign.summary import STATISTICS, values  # noqa: E402
from trackctl.store import Store, git_revision  # noqa: E402

PLOTTED = ("rms", "max", "final_max", "control_rms")
"""The composite indices drawn as distributions."""


def _png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _scalar(value: Any) -> float | None:
    """A number to plot against: the value itself, or the mean of a list of numbers."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, list) and value and all(isinstance(v, int | float) for v in value):
        return float(np.mean(value))
    return None


def distribution_figures(store: Store, campaign: Campaign) -> list[tuple[str, str]]:
    """``(caption, base64 PNG)`` of each plotted index: box plots, and index vs varied value."""
    figures = []
    varied = [*campaign.spec.get("grid", {}), *campaign.spec.get("draw", {})]
    for key in PLOTTED:
        frame = values(store, campaign.name, key)
        if frame.empty:
            continue
        groups = [frame.value[frame.controller == c].to_numpy() for c in campaign.controllers]
        present = [(c, g) for c, g in zip(campaign.controllers, groups, strict=True) if len(g)]
        fig, ax = plt.subplots(figsize=(7, 3.2))
        ax.boxplot([g for _, g in present], tick_labels=[c for c, _ in present], whis=(5, 95))
        ax.set_ylabel(key)
        ax.set_title(f"{campaign.name}: {key} over the ok runs (whiskers p5–p95)")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        figures.append((f"{key}: distribution per controller", _png(fig)))
        overrides = frame.overrides.map(json.loads)
        for name in varied:
            x = overrides.map(lambda o, n=name: _scalar(o.get(n)))
            if x.isna().all():
                continue
            fig, ax = plt.subplots(figsize=(7, 3.2))
            for controller in campaign.controllers:
                mask = (frame.controller == controller) & x.notna()
                ax.plot(x[mask], frame.value[mask], ".", label=controller, alpha=0.7)
            ax.set_xlabel(f"{name} (SI; the mean for a list)")
            ax.set_ylabel(key)
            ax.set_title(f"{campaign.name}: {key} against {name}")
            ax.legend(fontsize="small")
            ax.grid(True, alpha=0.3)
            fig.tight_layout()
            figures.append((f"{key} against {name}", _png(fig)))
    return figures


def render(store: Store, campaign: Campaign, summary: dict[str, Any], wall_time: float) -> str:
    """The campaign page."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("trackctl.report", "templates"),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
    )
    return env.get_template("campaign.html.j2").render(
        campaign=campaign,
        summary=summary,
        statistics=STATISTICS,
        spec_text=campaign.path.read_text(encoding="utf-8"),
        figures=distribution_figures(store, campaign),
        wall_time=wall_time,
        generated=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        version=trackctl.__version__,
        revision=git_revision(),
    )


def write_campaign_report(
    store: Store, campaign: Campaign, summary: dict[str, Any], path: Path, wall_time: float
) -> Path:
    """Write ``campaign.html`` to ``path`` and return it."""
    path.write_text(render(store, campaign, summary, wall_time), encoding="utf-8")
    return path
