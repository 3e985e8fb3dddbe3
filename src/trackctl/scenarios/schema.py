"""The shape of a scenario file, and the resolved scenario it validates into.

A scenario file (TOML) has these top-level keys::

    name, description          text
    sample_time                control period (s, or "1 ms")
    plant_step                 RK4 step (s); optional, must divide sample_time
    duration                   length of each run (s)
    seed                       default run seed
    state_bound                max |x| before a run is declared unstable
    error_bound                max |tracking error| (rad for joints) before a run is
                               declared unstable: a drive's following-error fault; optional
    assumptions                list of "what we chose and why" lines for the report
    [plant]                    the true plant: kind + its parameters
    [nominal]                  the model given to controllers: keys of [plant] whose values
                               differ (model error is always written out); with a different
                               kind, a complete model of its own
    [trajectory]               kind + parameters
    [sensor.NAME]              sensor stages (quantizer, noise, lag, velocity), applied in
                               file order or as listed in sensor.order; none: ideal
    [actuator.NAME]            actuator stages (saturation, rate_limit, effectiveness, bias),
                               applied to the command in order; none: ideal
    x0                         the plant's initial state (a list of every state entry);
                               omitted: the state sitting on the reference at t = 0
    [controllers.NAME]         kind + gains, one table per compared controller, with
                               optional gains_source (where the gains come from) or
                               tuned = {...} (how a baseline's gains were tuned)
    [identification]           optional, shared by every time-delay controller: its keys
                               (scheme, reading, bound, margin, duration, ...) sit under
                               each controller's own identification table, which may
                               override them, so one --set or sensitivity key
                               (identification.margin) moves every identified gain
    [metrics]                  final_window (s) for final_max
    study                      the paper file it reproduces (papers/NNN_....txt); a
                               scenario with a study is a paper scenario, one without a demo
    [published]                the paper's numbers and claims, for side-by-side display
                               only (see trackctl.scenarios.published)
    [[sensitivity]]            an assumption to sweep: key (as --set takes it), values or
                               scale (factors on the scenario's own value), and reason
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from annotated_types import Ge, Gt, Le, MinLen
from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator

from trackctl.core.accumulators import MetricSpec
from trackctl.scenarios.chain import ChainConfig
from trackctl.scenarios.published import Published
from trackctl.scenarios.registry import ComponentTable
from trackctl.scenarios.units import Time

PositiveTime = Annotated[Time, Gt(0)]

MAX_SEED = 2**63 - 1
"""Largest run seed: what a JAX key and the results store's BIGINT hold."""


class Strict(BaseModel):
    """Unknown keys are errors; values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


ChannelIndex = Literal["rms", "max", "mean", "std", "final_max"]
ChannelList = Annotated[list[Annotated[int, Ge(0)]], MinLen(1)]


GroupIndex = Literal["rms", "ms", "max", "mean", "final_max"]
WindowIndex = Literal["rms", "max", "mean"]


class PeakTable(Strict):
    """The largest ``|signal[channel]|`` (``signal`` ``output`` or ``state``) over the time
    window ``[start, stop)`` (s; default the whole run): an impact force, a mode's deflection.
    """

    signal: Literal["output", "state"]
    channel: Annotated[int, Ge(0)]
    start: Annotated[Time, Ge(0)] = 0.0
    stop: Annotated[Time, Gt(0)] | None = None


class FirstBelow(Strict):
    """The first time (s) the error channel ``channel`` falls below ``threshold`` in
    magnitude (its unit): a time to reach a force, a settling time.
    """

    channel: Annotated[int, Ge(0)]
    threshold: Annotated[float, Gt(0)]


class MetricsConfig(Strict):
    """``final_window``: length of the final window of ``final_max`` (s); 2 s as Xu & Yao,
    or the whole run when that is shorter and no window is given.

    Named indices, as a paper's tables give them (``trackctl.metrics.named_indices``):

    - ``channels``: ``max_error_angle_rad = ["max", 0]`` reports channel 0's max error under
      that key, beside the composite indices;
    - ``averages``: ``mean_rms_joint_rad = ["rms", [0, 1, 2]]`` the mean over those channels;
    - ``lists``: ``rms_joint_rad = ["rms", [0, 1, 2, 3, 4]]`` one value per listed channel;
    - ``cartesian = "mm"``: the flange's Cartesian position error per base axis and
      composite (``rms_x_mm`` … ``rms_cartesian_mm``, ``max_cartesian_mm``,
      ``mean_cartesian_mm``), for a model with forward kinematics;
    - ``rotation = "deg"``: ``rms_rotation_deg`` of the platform's rotation about z;
    - ``derived``: ``rms_joint_deg = ["rms", 57.29577951308232]`` a scalar index under a
      paper's name, times a unit factor.
        - ``groups``: ``rms_rate_error = ["rms", [3, 4, 5]]`` a composite index (rms, ms, max,
      mean, final_max) over a group of error channels;
    - ``windows``: ``rms_after_3s = ["rms", "3 s", "20 s"]`` a composite index (rms, max,
      mean) over a time window;
    - ``peaks``: ``peak_impact_force_n = {signal = "output", channel = 4, stop = "0.6 s"}``;
    - ``first_below``: ``time_to_force_s = {channel = 2, threshold = 0.5}``.
    """

    final_window: PositiveTime | None = None
    channels: dict[str, tuple[ChannelIndex, Annotated[int, Ge(0)]]] = Field(default_factory=dict)
    averages: dict[str, tuple[ChannelIndex, ChannelList]] = Field(default_factory=dict)
    lists: dict[str, tuple[ChannelIndex, ChannelList]] = Field(default_factory=dict)
    cartesian: Literal["m", "mm"] | None = None
    rotation: Literal["rad", "deg"] | None = None
    derived: dict[str, tuple[str, float]] = Field(default_factory=dict)
    groups: dict[str, tuple[GroupIndex, ChannelList]] = Field(default_factory=dict)
    windows: dict[str, tuple[WindowIndex, Time, Time]] = Field(default_factory=dict)
    peaks: dict[str, PeakTable] = Field(default_factory=dict)
    first_below: dict[str, FirstBelow] = Field(default_factory=dict)

    def window(self, duration: float) -> float:
        """The final window (s): as given, else 2 s or the whole run if that is shorter."""
        return min(2.0, duration) if self.final_window is None else self.final_window

    def spec(self, duration: float, sample_time: float) -> MetricSpec:
        """The table as the loop's ``MetricSpec`` (plain, hashable data) for a run of
        ``duration`` (s) at ``sample_time`` (s), windows in whole periods.
        """

        def period(t: float) -> int:
            return int(np.ceil(t / sample_time - 1e-9))

        end = period(duration)
        return MetricSpec(
            groups=tuple((name, key, tuple(c)) for name, (key, c) in self.groups.items()),
            windows=tuple(
                (name, key, period(a), period(b)) for name, (key, a, b) in self.windows.items()
            ),
            peaks=tuple(
                (
                    name,
                    p.signal,
                    p.channel,
                    period(p.start),
                    end if p.stop is None else period(p.stop),
                )
                for name, p in self.peaks.items()
            ),
            first_below=tuple(
                (name, f.channel, f.threshold) for name, f in self.first_below.items()
            ),
            final_window=self.window(duration),
            channels=tuple((name, key, c) for name, (key, c) in self.channels.items()),
            averages=tuple((name, key, tuple(c)) for name, (key, c) in self.averages.items()),
            lists=tuple((name, key, tuple(c)) for name, (key, c) in self.lists.items()),
            cartesian=self.cartesian,
            rotation=self.rotation,
            derived=tuple((name, key, factor) for name, (key, factor) in self.derived.items()),
        )


class Sensitivity(Strict):
    """One assumption a study's verdicts are tested against: ``key`` (a dotted key, as
    ``--set`` takes it) set to each of ``values``, or to each factor of ``scale`` times the
    scenario's own value there, one key at a time; ``reason`` says which assumption it
    probes ("joint friction is not published; literature range").
    """

    key: Annotated[str, MinLen(1)]
    values: Annotated[list[Any], MinLen(1)] | None = None
    scale: Annotated[list[float], MinLen(1)] | None = None
    reason: Annotated[str, MinLen(1)]

    @model_validator(mode="after")
    def _one_form(self) -> Sensitivity:
        if (self.values is None) == (self.scale is None):
            raise ValueError("give exactly one of values = [...] or scale = [...]")
        return self


NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
"""What a scenario, controller or campaign name may be: it becomes a file or folder name."""

Name = Annotated[str, StringConstraints(pattern=NAME_PATTERN, max_length=100)]


class ScenarioFile(Strict):
    """Top level of a scenario file; component tables are validated by their own kind."""

    name: Name
    description: str = ""
    sample_time: PositiveTime
    plant_step: PositiveTime | None = None
    duration: PositiveTime
    seed: Annotated[int, Ge(0), Le(MAX_SEED)] = 0
    state_bound: Annotated[float, Gt(0)] = 1e6
    error_bound: Annotated[float, Gt(0)] | None = None
    assumptions: list[str] = Field(default_factory=list)
    plant: dict[str, Any]
    nominal: dict[str, Any] = Field(default_factory=dict)
    trajectory: dict[str, Any]
    sensor: dict[str, Any] = Field(default_factory=dict)
    actuator: dict[str, Any] = Field(default_factory=dict)
    controllers: Annotated[dict[Name, dict[str, Any]], MinLen(1)]
    identification: dict[str, Any] | None = None
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    study: str | None = None
    published: Published = Field(default_factory=Published)
    x0: Annotated[list[float], MinLen(1)] | None = None
    sensitivity: list[Sensitivity] = Field(default_factory=list)


class Scenario(Strict):
    """A validated scenario: every component table typed by its registered config.

    ``source`` names the file and the ``--set`` overrides it came from; ``resolved`` is the
    full table after overrides (what a results store records).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    source: str
    resolved: dict[str, Any]
    name: str
    description: str
    sample_time: float
    plant_step: float | None
    duration: float
    seed: int
    state_bound: float
    error_bound: float | None
    assumptions: list[str]
    plant: ComponentTable
    nominal: ComponentTable
    trajectory: ComponentTable
    sensor: ChainConfig
    actuator: ChainConfig
    controllers: dict[str, ComponentTable]
    identification: dict[str, Any] | None = None
    metrics: MetricsConfig
    study: str | None
    published: Published
    x0: list[float] | None
    sensitivity: list[Sensitivity]
