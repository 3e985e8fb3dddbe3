"""Registry of the component kinds a scenario can name, filled by a decorator.

Each entry maps ``(kind, name)`` to the pydantic config class that validates that
component's scenario table and builds it. Component modules register their config::

    @register("plant", "planar2")
    class Planar2Config(ComponentConfig): ...

Kinds and the ``build`` signature their configs implement:

- ``plant``:      ``build() -> Plant``
- ``controller``: ``build(model, sample_time) -> Controller`` (``model`` is the nominal plant)
- ``trajectory``: ``build() -> Trajectory``
- ``sensor``:     ``build(plant, sample_time) -> Sensor``
- ``actuator``:   ``build(plant, sample_time) -> Actuator``
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict

KINDS = ("plant", "controller", "trajectory", "sensor", "actuator")

_REGISTRY: dict[str, dict[str, type[ComponentConfig]]] = {kind: {} for kind in KINDS}


class ComponentConfig(BaseModel):
    """Base of every component config: unknown keys are errors, values are immutable.

    Subclasses declare ``kind: Literal[name]`` and ``example``: a table that validates and
    builds, used by the conformance checks and the documentation.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    example: ClassVar[dict[str, Any]] = {}


def register(kind: str, name: str):
    """Class decorator adding a config class to the registry under ``(kind, name)``."""
    if kind not in KINDS:
        raise ValueError(f"unknown component kind {kind!r}; expected one of {', '.join(KINDS)}")

    def add(cls: type[ComponentConfig]) -> type[ComponentConfig]:
        if name in _REGISTRY[kind]:
            raise ValueError(f"{kind} {name!r} is registered twice")
        _REGISTRY[kind][name] = cls
        return cls

    return add


def names(kind: str) -> list[str]:
    """Registered names of one kind, sorted."""
    _load_all()
    return sorted(_REGISTRY[kind])


def lookup(kind: str, name: str) -> type[ComponentConfig]:
    """The config class of ``(kind, name)``.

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
    """The component ``(kind, name)`` built from its config's ``example`` with ``args``
    (a controller's model and sample time, a stage's plant and sample time)."""
    cls = lookup(kind, name)
    return cls.model_validate({"kind": name, **cls.example}).build(*args)


def _load_all() -> None:
    """Import the component packages so that their decorators have run."""
    import trackctl.actuation  # noqa: F401
    import trackctl.controllers  # noqa: F401
    import trackctl.plants  # noqa: F401
    import trackctl.sensing  # noqa: F401
    import trackctl.trajectories  # noqa: F401
