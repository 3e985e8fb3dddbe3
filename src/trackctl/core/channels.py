"""Choosing the channels a sensing or actuation stage acts on."""

from __future__ import annotations

import numpy as np

from trackctl.core.vectors import per_channel
from trackctl.errors import FieldError


def select(channels: list[int] | None, width: int, default: range) -> list[int]:
    """The channel indices a stage acts on, checked against the signal's ``width``.

    Raises
    ------
    FieldError
        On ``channels`` for an index outside ``[0, width)`` or a repeated index.
    """
    chosen = list(default) if channels is None else list(channels)
    for c in chosen:
        if not 0 <= c < width:
            raise FieldError(
                "channels", f"channel {c} does not exist: the signal has {width} (0..{width - 1})"
            )
    if len(set(chosen)) != len(chosen):
        raise FieldError("channels", f"channels repeat: {chosen}")
    return chosen


def spread(key: str, value: float | list[float], chosen: list[int], width: int) -> np.ndarray:
    """A ``width`` vector with ``value`` (one per chosen channel, or one for all) on ``chosen``."""
    out = np.zeros(width)
    out[chosen] = per_channel(key, value, len(chosen))
    return out
