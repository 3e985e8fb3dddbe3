"""Registry of the component kinds a scenario can name, filled by a decorator.

Each entry maps ``(kind, name)`` to the pydantic table class that validates that
component's scenario table and builds it. The tables live in ``trackctl.scenarios.tables``
(one module per component family); they import the components, never the other way round::

    @register("plant", "planar2")
    class Planar2Table(ComponentTable): ...

Kinds and the ``build`` signature their tables implement:

- ``plant``:      ``build() -> Plant``
- ``controller``: ``build(context: DesignContext) -> Controller``; a controller table also
  names what it ``requires`` of the nominal model, checked once at build
- ``trajectory``: ``build(model) -> Trajectory`` (``model`` is the nominal plant)
- ``sensor``:     ``build(plant, sample_time) -> Sensor``
- ``actuator``:   ``build(plant, sample_time) -> Actuator``
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

from annotated_types import Ge, Gt, MinLen
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from trackctl.core.protocols import (
    FlexibleLink,
    Kinematic,
    MechanicalPlant,
    ParallelMachine,
    SerialKinematic,
)
from trackctl.errors import FieldError
from trackctl.scenarios.units import unit_of

KINDS = ("plant", "controller", "trajectory", "sensor", "actuator")

_REGISTRY: dict[str, dict[str, type[ComponentTable]]] = {kind: {} for kind in KINDS}


@dataclass(frozen=True)
class Requirement:
    """Something a controller, a trajectory or an index needs of a plant model.

    Attributes
    ----------
    what : str
        What it needs, for the error message ("a fully actuated rigid model ...").
    met_by : callable
        Whether a plant has it (a check on declared protocols).
    """

    what: str
    met_by: Callable[[Any], bool]


RIGID = Requirement(
    "a fully actuated rigid model (mass matrix, bias, inverse dynamics; as many coordinates "
    "as inputs)",
    lambda m: isinstance(m, MechanicalPlant) and int(m.n_dof) == int(m.n_input),
)
FLEXIBLE = Requirement(
    "a flexible-link model with a pseudo-coordinate map (plant kind flexible_rp)",
    lambda m: isinstance(m, FlexibleLink),
)
SERIAL = Requirement(
    "a serial arm model with forward kinematics and a Jacobian (plant kind serial)",
    lambda m: isinstance(m, SerialKinematic) and not isinstance(m, ParallelMachine),
)
PARALLEL = Requirement(
    "a parallel machine model with an inverse geometric model (plant kind h4, veloce)",
    lambda m: isinstance(m, ParallelMachine),
)
KINEMATIC = Requirement(
    "forward kinematics (a serial arm or a parallel machine)", lambda m: isinstance(m, Kinematic)
)


@dataclass
class DesignContext:
    """What a controller's design sees: the nominal model, the control period and the task.

    Attributes
    ----------
    model : Plant
        The nominal model the controller is designed on.
    sample_time : float
        Control period (s).
    trajectory : Trajectory
        The scenario's reference (offline identification samples it).
    memo : dict
        Results of expensive offline design shared by the controllers of one build (or by
        every case of a campaign, which passes one memo): task samples, gain fits.
    machine : Any
        What a design made by experiments on the machine may use (iterative learning over
        trials, an identification pass): a ``Plan`` of the true plant, the sensing and
        actuation chains, the timing, ``x0`` and the run seed, without controllers; None
        where no machine is at hand (conformance examples).
    """

    model: Any
    sample_time: float
    trajectory: Any
    memo: dict = field(default_factory=dict)
    machine: Any = None


class ComponentTable(BaseModel):
    """Base of every component table: unknown keys are errors, values are immutable.

    Subclasses declare ``kind: Literal[name]`` and ``example``: a table that validates and
    builds, used by the conformance checks and the documentation.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    example: ClassVar[dict[str, Any]] = {}
    units: ClassVar[dict[str, str]] = {}
    """Units of plain-number fields (``{"density": "kg/m³"}``); a field written as a
    quantity (``Length``, ``quantity("torque")``) declares its own."""

    @classmethod
    def unit_of(cls, name: str) -> str | None:
        """The unit the field ``name`` holds its value in (SI), or None for a pure number."""
        if name in cls.units:
            return cls.units[name]
        info = cls.model_fields.get(name)
        return None if info is None else unit_of(info.metadata)

    if TYPE_CHECKING:  # declared by every registered table (a pydantic field there)
        kind: str

        def build(self, *args: Any) -> Any:
            """The component this table describes."""


def _box(box: tuple[float, float]) -> tuple[float, float]:
    if not box[0] < box[1]:
        raise ValueError("a box [low, high] needs low < high")
    return box


class Tuned(ComponentTable):
    """How a controller's committed gains were obtained by tuning (a baseline whose gains the
    paper omits): ``method`` ``pso`` or ``grad``, ``budget`` (objective evaluations; every
    tuned controller of a study gets the same), ``objective`` (an index, with a statistic
    over seeds: ``rms``, ``rms_cartesian_mm``), ``seed`` (the training run's seed),
    ``params`` (each tuned design input and its ``[low, high]`` box; ``kp[1]`` for one
    channel), ``particles`` (PSO), ``log`` (the params searched on a log scale, PSO: a
    factor spanning decades) and ``effort_limit`` (true: a candidate whose peak |input| on
    any channel exceeds the scenario's ``[published.effort] limit`` is rejected, its
    objective +inf). ``trackctl reproduce --retune`` reruns it.
    """

    method: Literal["pso", "grad"]
    budget: Annotated[int, Gt(0)]
    objective: str = "rms"
    seed: Annotated[int, Ge(0)] = 0
    params: Annotated[dict[str, Annotated[tuple[float, float], AfterValidator(_box)]], MinLen(1)]
    particles: Annotated[int, Ge(2)] = 30
    log: list[str] = Field(default_factory=list)
    effort_limit: bool = False

    @model_validator(mode="after")
    def _log_keys(self) -> Tuned:
        for key in self.log:
            if key not in self.params:
                raise ValueError(f"log names {key!r}, not one of params ({', '.join(self.params)})")
            if self.params[key][0] <= 0:
                raise ValueError(f"log-scale {key!r} needs a box with low > 0")
        return self

    def param_texts(self) -> list[str]:
        """Each param as ``trackctl tune --param`` takes it (``KEY=LOW:HIGH[:log]``)."""
        return [
            f"{k}={lo}:{hi}" + (":log" if k in self.log else "")
            for k, (lo, hi) in self.params.items()
        ]

    def iterations(self) -> int:
        """PSO iterations (after the initial swarm) or gradient steps within the budget."""
        if self.method == "pso":
            return max(self.budget // self.particles - 1, 1)
        return self.budget


class ControllerTable(ComponentTable):
    """Base of every controller table.

    A controller is built in two steps so that tuning can move any design number without
    going back through the table: ``inputs(context)`` validates the table and returns the
    design's numeric inputs (per-channel arrays, gain matrices, identified gains), and
    ``design(context, inputs)`` calls the law's design constructor on them — traceable where
    the law's design maths is, so a gradient or a vmapped swarm can move an input and every
    value derived from it. ``requires`` names what the nominal model must offer.
    """

    requires: ClassVar[tuple[Requirement, ...]] = ()
    example_plant: ClassVar[str] = "planar2"
    """The plant kind the table's ``example`` is written for (conformance, latency)."""

    gains_source: str | None = None
    """Where the gains come from ("004 Table II", "chosen: ...")."""
    tuned: Tuned | None = None
    """How the gains were tuned, for a baseline whose gains the paper omits."""

    def requirements(self) -> tuple[Requirement, ...]:
        """What this table's controller needs of the nominal model (``requires``)."""
        return self.requires

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs, validated (``FieldError`` naming the key)."""
        raise NotImplementedError

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> Any:
        """The controller designed from ``inputs``."""
        raise NotImplementedError

    def artifacts(self, context: DesignContext) -> dict[str, Any]:
        """What the design made besides the controller (e.g. an offline gain fit)."""
        return {}

    def build(self, context: DesignContext) -> Any:
        """``design(context, inputs(context))``."""
        return self.design(context, self.inputs(context))


def register(kind: str, name: str):
    """Class decorator adding a table class to the registry under ``(kind, name)``."""
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}; expected one of {', '.join(KINDS)}")

    def add(cls: type[ComponentTable]) -> type[ComponentTable]:
        if name in _REGISTRY[kind]:
            raise ValueError(f"{kind} {name!r} is registered twice")
        _REGISTRY[kind][name] = cls
        return cls

    return add


def names(kind: str) -> list[str]:
    """Registered names of one kind, sorted."""
    _load_all()
    return sorted(_REGISTRY[kind])


def lookup(kind: str, name: str) -> type[ComponentTable]:
    """The table class of ``(kind, name)``.

    Raises
    ------
    KeyError
        With a message listing the registered names of that kind.
    """
    _load_all()
    try:
        return _REGISTRY[kind][name]
    except KeyError:
        raise KeyError(
            f"unknown {kind} kind {name!r}; expected one of {', '.join(sorted(_REGISTRY[kind]))}"
        ) from None


def build_example(kind: str, name: str, *args):
    """The component ``(kind, name)`` built from its table's ``example`` with ``args``
    (a controller's model and sample time, a stage's plant and sample time).
    """
    cls = lookup(kind, name)
    table = cls.model_validate({"kind": name, **cls.example})
    if kind == "controller":
        assert isinstance(table, ControllerTable)
        model, sample_time = args
        for requirement in table.requirements():
            if not requirement.met_by(model):
                raise FieldError("kind", f"{name} needs {requirement.what}")
        return table.build(DesignContext(model=model, sample_time=sample_time, trajectory=None))
    return table.build(*args)


def _load_all() -> None:
    """Import the table modules so that their decorators have run."""
    import trackctl.scenarios.tables  # noqa: F401
