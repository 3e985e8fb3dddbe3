"""Running plans: one controller over a batch of cases, as vmapped closed loops.

Every run trackctl makes goes through ``run``: a single run is a batch of one. The plans'
components are split into arrays and static structure (``equinox.partition``); plans
whose structure, array shapes, timing and indices agree are stacked and run as one
``jax.vmap`` of ``closed_loop``, ``size`` at a time. A chunk smaller than ``size`` is padded
with copies of its first case (discarded), so every chunk of a campaign reuses one compiled
loop. With ``shared_leaves`` only the leaves that differ between a group's runs get the batch
axis; the others (a trajectory, a nominal model, gains every case shares) enter the loop once,
so their arithmetic is done once per period instead of once per run. The indices come from
the loop's sums (``trackctl.core.accumulators``), recorded or not.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.core import accumulators
from trackctl.core.accumulators import Indices, MetricSpec
from trackctl.core.plan import Plan
from trackctl.core.protocols import FinalIndices
from trackctl.core.result import RunResult
from trackctl.core.simulate import LoopSamples, closed_loop, to_trace
from trackctl.core.timing import LoopTiming


def signature(tree: Any) -> tuple:
    """What must agree for runs to share one vmapped loop: structure, shapes, static values."""
    dynamic, static = eqx.partition(tree, eqx.is_array)
    leaves, treedef = jax.tree_util.tree_flatten(dynamic)
    static_leaves, static_def = jax.tree_util.tree_flatten(static)
    shapes = tuple((np.shape(leaf), np.asarray(leaf).dtype.str) for leaf in leaves)
    return treedef, shapes, static_def, tuple(map(repr, static_leaves))


def stack(trees: list) -> tuple[Any, Any]:
    """Stack pytrees of one signature along a new leading axis: ``(dynamic, static)``."""
    parts = [eqx.partition(t, eqx.is_array) for t in trees]
    dynamic = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *[d for d, _ in parts])
    return dynamic, parts[0][1]


def varied_leaves(leaves: Sequence[np.ndarray]) -> tuple[bool, ...]:
    """Which stacked leaves (leading axis: runs) differ between runs, bit for bit.

    Compared as bytes, so ``-0.0`` and ``0.0`` differ and equal NaNs agree: a leaf marked
    shared holds the very same bits in every run.
    """
    varied = []
    for leaf in leaves:
        flat = np.ascontiguousarray(leaf).reshape(leaf.shape[0], -1).view(np.uint8)
        varied.append(bool(flat.shape[0] > 1 and (flat != flat[:1]).any()))
    return tuple(varied)


def loop_indices(
    inputs: tuple[Any, Any, Any, Any, Any, Any],
    key: jax.Array,
    timing: LoopTiming,
    metrics: MetricSpec,
    record: bool = False,
) -> tuple[jax.Array, Indices, LoopSamples | None]:
    """Divergence time, indices and (recorded) samples of one loop: traceable, vmappable and
    differentiable. ``inputs`` is ``(plant, controller, trajectory, sensor, actuator, x0)``.
    """
    plant, controller, trajectory, sensor, actuator, x0 = inputs
    result = closed_loop(
        plant, controller, trajectory, sensor, actuator, x0, key,
        timing=timing, metrics=metrics, record=record,
    )  # fmt: skip
    indices = accumulators.finish(result.sums, metrics, timing.sample_time)
    if isinstance(controller, FinalIndices):
        own = controller.final_indices(result.controller_state, plant)
        indices = indices._replace(composite={**indices.composite, **own})
    return result.diverged_at, indices, result.samples


@eqx.filter_jit
def _batched(dynamic, static, keys, timing: LoopTiming, metrics: MetricSpec, record: bool):
    def one(d, k):
        return loop_indices(eqx.combine(d, static), k, timing, metrics, record)

    return jax.vmap(one)(dynamic, keys)


@eqx.filter_jit
def _batched_shared(
    varied: list,
    shared: list,
    static,
    seeds,
    layout: tuple[Any, tuple[bool, ...]],
    timing: LoopTiming,
    metrics: MetricSpec,
    record: bool,
):
    """``_batched`` with only the ``varied`` leaves batched; ``layout`` is the dynamic
    tree's ``(treedef, varied mask)``. Each run's key is made from its seed in here.
    """
    treedef, mask = layout

    def one(v, seed):
        own, common = iter(v), iter(shared)
        leaves = [next(own) if m else next(common) for m in mask]
        dynamic = jax.tree_util.tree_unflatten(treedef, leaves)
        inputs = eqx.combine(dynamic, static)
        return loop_indices(inputs, jax.random.key(seed), timing, metrics, record)

    return jax.vmap(one)(varied, seeds)


def _chunks(
    trees: list,
    seeds: np.ndarray,
    chunk_size: int,
    pad: bool,
    shared_leaves: bool,
    timing: LoopTiming,
    metrics: MetricSpec,
    record: bool,
):
    """Yield ``(rows, (diverged_at, indices, samples))`` of each chunk of one group's runs.

    ``rows`` are positions in ``trees``; a chunk short of ``chunk_size`` is padded (with
    ``pad``) by its first run, whose padded results are dropped by the caller.
    """
    if not shared_leaves:
        for lo in range(0, len(trees), chunk_size):
            rows = list(range(lo, min(lo + chunk_size, len(trees))))
            picked = rows + [rows[0]] * ((chunk_size - len(rows)) if pad else 0)
            dynamic, static = stack([trees[i] for i in picked])
            keys = jax.vmap(jax.random.key)(jnp.asarray(seeds[picked]))
            yield rows, jax.device_get(_batched(dynamic, static, keys, timing, metrics, record))
        return
    dynamic, static = stack(trees)
    leaves, treedef = jax.tree_util.tree_flatten(dynamic)
    mask = varied_leaves(leaves)
    shared = [leaf[0] for leaf, m in zip(leaves, mask, strict=True) if not m]
    per_run = [leaf for leaf, m in zip(leaves, mask, strict=True) if m]
    for lo in range(0, len(trees), chunk_size):
        rows = list(range(lo, min(lo + chunk_size, len(trees))))
        take = np.asarray(rows + [rows[0]] * ((chunk_size - len(rows)) if pad else 0))
        out = _batched_shared(
            [leaf[take] for leaf in per_run],
            shared,
            static,
            seeds[take],
            (treedef, mask),
            timing,
            metrics,
            record,
        )
        yield rows, jax.device_get(out)


def group_key(plan: Plan, controller: str) -> tuple:
    """What must agree for two plans' runs of ``controller`` to be stacked in one vmapped
    loop: the loop signature (tree, leaf shapes and dtypes, static fields), timing, indices.
    """
    return signature(plan.loop_inputs(controller)), plan.timing, plan.metrics


def channel_labels(plant: Any) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """Names and units of a plant's error and command channels, for stores and tables."""
    names, units = plant.signal_names(), plant.signal_units()
    n_error = accumulators.error_width(plant)
    if n_error == plant.n_tracked:
        error_names = list(names["output"][:n_error])
        error_units = list(units["output"][:n_error])
    else:
        error_names = [f"e{i + 1}" for i in range(n_error)]
        error_units = ["–"] * n_error
    return (
        {"error": error_names, "command": list(names["input"])},
        {"error": error_units, "command": list(units["input"])},
    )


def run(
    plans: Sequence[Plan],
    controller: str,
    seeds: Sequence[int],
    *,
    record: bool = False,
    size: int | None = None,
    cases: Sequence[int] | None = None,
    traces: bool = True,
    shared_leaves: bool = False,
) -> RunResult:
    """Run ``controller`` of every plan, plan ``i`` with run seed ``seeds[i]``.

    Parameters
    ----------
    plans : sequence of Plan
        The cases; each must have ``controller``.
    controller : str
    seeds : sequence of int
        One run seed per plan.
    record : bool
        Keep each run's trace (a single run for the report does; campaigns do not).
    size : int, optional
        Runs per vmapped chunk (default: all of a group at once).
    cases : sequence of int, optional
        Case indices to carry into the result (default ``0 … B−1``).
    traces : bool
        With ``record``, keep each run's trace (default). Without, a recorded loop gives
        only its indices: the same compiled loop as a recorded run of the same chunk size,
        so that runs whose traces nobody reads can share its compilation.
    shared_leaves : bool
        Batch only the leaves that differ between the runs of a group (bit for bit); the
        others enter the compiled loop once. The same numbers as without up to rounding
        (within 1e-13 relative on the planar2 campaign tests), faster for
        campaigns that vary a few parameters; the compiled loop depends on which leaves
        vary, so calls that vary different leaves do not share it.

    Returns
    -------
    RunResult
        In the order of ``plans``.
    """
    start = time.perf_counter()
    if len(plans) != len(seeds):
        raise ValueError(f"{len(plans)} plans but {len(seeds)} seeds")
    groups: dict[tuple, list[int]] = {}
    for i, plan in enumerate(plans):
        groups.setdefault(group_key(plan, controller), []).append(i)
    n = len(plans)
    diverged = np.full(n, np.inf)
    composite: dict[str, np.ndarray] = {}
    per_channel: dict[str, dict[str, np.ndarray]] = {}
    lists: dict[str, np.ndarray] = {}
    kept: list[Any] = [None] * n
    seed_array = np.asarray([int(s) for s in seeds], dtype=np.int64)
    for members in groups.values():
        first = plans[members[0]]
        chunk_size = len(members) if size is None else size
        trees = [plans[m].loop_inputs(controller) for m in members]
        chunks = _chunks(
            trees,
            seed_array[members],
            chunk_size,
            size is not None,
            shared_leaves,
            first.timing,
            first.metrics,
            record,
        )
        for positions, (div, indices, samples) in chunks:
            chunk = [members[p] for p in positions]
            rows = np.asarray(chunk)
            diverged[rows] = div[: len(chunk)]
            for key, value in indices.composite.items():
                composite.setdefault(key, np.zeros(n))[rows] = value[: len(chunk)]
            for signal, per_key in indices.per_channel.items():
                for key, value in per_key.items():
                    target = per_channel.setdefault(signal, {})
                    target.setdefault(key, np.zeros((n, value.shape[-1])))[rows] = value[
                        : len(chunk)
                    ]
            for key, value in indices.lists.items():
                lists.setdefault(key, np.zeros((n, value.shape[-1])))[rows] = value[: len(chunk)]
            if record and traces:
                for j, m in enumerate(chunk):
                    one = jax.tree_util.tree_map(lambda a, j=j: a[j], samples)
                    kept[m] = to_trace(
                        one, float(div[j]), plans[m].plant, plans[m].timing.sample_time
                    )
    names, units = channel_labels(plans[0].plant)
    order = [k for k in plans[0].metrics.scalar_keys() if k in composite]
    composite = {k: composite[k] for k in order + [k for k in composite if k not in order]}
    return RunResult(
        controller=controller,
        seeds=tuple(int(s) for s in seeds),
        diverged_at=diverged,
        metrics=composite,
        per_channel=per_channel,
        lists=lists,
        channel_names=names,
        channel_units=units,
        traces=tuple(kept) if record and traces else None,
        wall_time=(time.perf_counter() - start) / max(n, 1),
        cases=tuple(range(n)) if cases is None else tuple(int(c) for c in cases),
    )
