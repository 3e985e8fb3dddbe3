"""The timing of one closed loop, worked out once when a run is planned.

``LoopTiming.of`` checks the relations a scenario's numbers must satisfy (the control period
is a whole number of plant steps, the duration a whole number of control periods, the final
window no longer than the run) and gives the static numbers the compiled loop needs.
Everything that runs a loop (a single run, a campaign batch, a tuning swarm) takes its
timing from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from trackctl.core.integrators import steps_per_period, whole_periods

DEFAULT_STATE_BOUND = 1e6
"""Default bound on ``max |x|``; past it a run is declared unstable."""


def final_window_mask(time: np.ndarray, final_window: float) -> np.ndarray:
    """Samples of the last ``final_window`` seconds (for ``final_max``), with a relative
    tolerance so that a window of whole periods includes its first sample's rounding.
    """
    return time >= time[-1] - final_window + 1e-12 * max(1.0, abs(time[-1]))


def first_in_window(n_periods: int, sample_time: float, final_window: float) -> int:
    """The first period ``k`` that ``final_window_mask`` keeps, found without building the
    whole time axis (the same float comparison, at the two periods either side).
    """
    last = (n_periods - 1) * sample_time
    threshold = last - final_window + 1e-12 * max(1.0, abs(last))
    k = max(int(np.ceil(threshold / sample_time)) - 1, 0)
    while k < n_periods - 1 and not k * sample_time >= threshold:
        k += 1
    return k


@dataclass(frozen=True)
class LoopTiming:
    """Static timing of a compiled loop: what every run of one batch shares.

    Attributes
    ----------
    sample_time : float
        Control period ``Ts`` (s).
    n_periods : int
        Control periods in the run.
    substeps : int
        RK4 plant steps per control period.
    state_bound : float
        A state with ``max |x|`` above this is declared diverged.
    final_from : int
        First period of the final window of ``final_max``.
    error_bound : float
        A tracking error with ``max |e|`` above this (the error's units: rad for joints) is
        declared lost, as a drive's following-error fault stops a machine; ``inf``: none.
    """

    sample_time: float
    n_periods: int
    substeps: int
    state_bound: float = DEFAULT_STATE_BOUND
    final_from: int = 0
    error_bound: float = math.inf

    @classmethod
    def of(
        cls,
        sample_time: float,
        duration: float,
        plant_step: float | None = None,
        state_bound: float = DEFAULT_STATE_BOUND,
        final_window: float | None = None,
        error_bound: float = math.inf,
    ) -> LoopTiming:
        """The timing of a run of ``duration`` (s) at ``sample_time`` (s), RK4 steps of
        ``plant_step`` (s; default one per period), with a final window of
        ``final_window`` (s; default: the whole run) and a following-error bound
        ``error_bound`` (default none).

        Raises
        ------
        ValueError
            If the control period is not a whole number of plant steps, the duration not a
            whole number of control periods, or the final window is longer than the run;
            the message names the numbers.
        """
        substeps = steps_per_period(sample_time, sample_time if plant_step is None else plant_step)
        n_periods = whole_periods(duration, sample_time)
        final_from = 0
        if final_window is not None:
            if not final_window <= duration * (1 + 1e-12):
                raise ValueError(
                    f"final_window ({final_window} s) is longer than the run (duration "
                    f"{duration} s)"
                )
            final_from = first_in_window(n_periods, sample_time, final_window)
        return cls(
            sample_time, n_periods, substeps, float(state_bound), final_from, float(error_bound)
        )

    @property
    def duration(self) -> float:
        """Length of the run (s)."""
        return self.n_periods * self.sample_time
