"""Reading scenario files, applying ``--set`` overrides, and validating with clear errors."""

from __future__ import annotations

import copy
import tomllib
import typing
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from pydantic import BaseModel, ValidationError

from trackctl.errors import ScenarioError, scenario_errors
from trackctl.scenarios import registry
from trackctl.scenarios.chain import ChainConfig
from trackctl.scenarios.schema import Scenario, ScenarioFile

M = TypeVar("M", bound=BaseModel)

COMPONENT_TABLES = {"plant": "plant", "trajectory": "trajectory"}
"""Top-level scenario tables holding one component, and the registry kind of each."""

CHAIN_TABLES = ("sensor", "actuator")
"""Top-level scenario tables holding a chain of named stages of that registry kind."""


def key_path(key: str) -> list[str]:
    """The parts of a dotted key, TOML's way: ``controllers."gain_0.8".kp`` is three parts
    (a quoted part may hold dots); a bare ``a.b.c`` splits on the dots.

    Raises
    ------
    ValueError
        For an empty key or an empty part.
    """
    key = key.strip()
    try:
        node: Any = tomllib.loads(f"{key} = 0")
        path = []
        while isinstance(node, dict) and len(node) == 1:
            ((part, node),) = node.items()
            path.append(part)
    except (tomllib.TOMLDecodeError, RecursionError):
        path = key.split(".")
    if not path or not all(path):
        raise ValueError(f"expected a dotted KEY (e.g. plant.payload), got {key!r}")
    return path


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=VALUE"`` into a key path and a value parsed as TOML.

    A value that is not valid TOML (``quintic``) is taken as a string. A key part holding
    dots is quoted: ``controllers."gain_0.8".kp=400``.

    Raises
    ------
    ValueError
        If ``text`` has no ``=`` or an empty key.
    """
    key, sep, value = text.partition("=")
    if not sep:
        raise ValueError(f"--set expects KEY=VALUE with a dotted KEY, got {text!r}")
    try:
        path = key_path(key)
    except ValueError:
        raise ValueError(f"--set expects KEY=VALUE with a dotted KEY, got {text!r}") from None
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    except RecursionError:
        raise ValueError(f"--set {key.strip()}: the value is nested too deeply") from None
    return path, parsed


def set_value(raw: dict[str, Any], path: list[str], value: Any, label: str) -> None:
    """Set ``raw[path[0]][path[1]]... = value`` in place, creating tables as needed.

    Raises
    ------
    ValueError
        If a key on the way holds a value, not a table; the message starts with ``label``.
    """
    node = raw
    for i, part in enumerate(path[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ValueError(f"{label}: {'.'.join(path[: i + 1])} is a value, not a table")
        node = child
    node[path[-1]] = value


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """A copy of ``raw`` with each ``KEY=VALUE`` override set (tables created as needed)."""
    out = copy.deepcopy(raw)
    for text in overrides:
        path, value = parse_override(text)
        set_value(out, path, value, f"--set {text!r}")
    return out


def quoted(part: str) -> str:
    """A key part as written in a dotted key: bare, or TOML-quoted if it is not a bare key."""
    if part and all(c.isalnum() or c in "_-" for c in part):
        return part
    return '"' + part.replace("\\", "\\\\").replace('"', '\\"') + '"'


def flatten_table(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` as ``{"a.b": 1}``: an override file's tables as dotted keys (a part
    holding a dot is quoted: ``controllers."gain_0.8".kp``).
    """
    flat: dict[str, Any] = {}
    for key, value in table.items():
        dotted_key = f"{prefix}.{quoted(key)}" if prefix else quoted(key)
        if isinstance(value, dict) and value:
            flat.update(flatten_table(value, dotted_key))
        else:
            flat[dotted_key] = value
    return flat


_TYPE_TAGS = {"float", "int", "str", "bool", "list", "dict", "none"}


def dotted(loc: tuple[Any, ...], table: Any = None) -> str:
    """``("terms", 0, "amplitude")`` as ``"terms[0].amplitude"``, union tags left out.

    Pydantic puts the union member it tried into the location (``constrained-float``,
    ``list[float]``); a part is a key of the user's ``table`` when the table has it there,
    which tells a key like ``kp[0]`` from a tag like ``list[float]``. A key that is not a
    bare TOML key is quoted. Without ``table``, parts that look like tags are left out.
    """
    key = ""
    node = table
    for part in loc:
        if isinstance(part, int) and isinstance(node, list) and 0 <= part < len(node):
            node = node[part]
            key += f"[{part}]"
        elif isinstance(node, dict) and part in node:
            node = node[part]
            key += f".{quoted(str(part))}" if key else quoted(str(part))
        elif table is None and not (
            isinstance(part, str) and (not part.isidentifier() or part in _TYPE_TAGS)
        ):
            key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
        elif (
            table is not None
            and isinstance(node, dict)
            and isinstance(part, str)
            and (part.isidentifier() and part not in _TYPE_TAGS)
        ):  # a missing key: named, and the walk ends
            key += f".{part}" if key else part
            node = None
    return key


def _describe(error: Any, model: type[BaseModel], table: Any) -> tuple[str, str]:
    """Dotted key and a one-line message for one pydantic error in ``table``."""
    key = dotted(error["loc"], table)
    kind = error["type"]
    if kind == "extra_forbidden":
        message = f"unknown key {error['loc'][-1]!r}"
        if len(error["loc"]) == 1:
            accepted = ", ".join(k for k in model.model_fields if k != "kind")
            message += f" (accepted here: {accepted})"
        return key, message
    if kind == "missing":
        return key, "required key is missing"
    message = error["msg"].removeprefix("Value error, ")
    given = repr(error.get("input"))
    if not error["loc"] or given in message:
        return key, message
    return key, f"{message} (got {given})"


def _under(prefix: str, key: str) -> str:
    """``key`` inside the table at ``prefix`` (either may be empty)."""
    return ".".join(p for p in (prefix, key) if p)


MAX_LISTED = 3
"""How many problems of one table an error message lists (the first names the key)."""


def _accepts_bool(annotation: Any) -> bool:
    """Whether a field's type admits a boolean (``bool`` anywhere in it, or ``Any``)."""
    if annotation is bool or annotation is Any:
        return True
    return any(_accepts_bool(arg) for arg in typing.get_args(annotation))


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models a field's type holds (a nested table, a list of tables)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]


def bool_as_number(model: type[BaseModel], table: Any, prefix: str = "") -> str | None:
    """The dotted key of the first boolean given where ``model`` expects a number (pydantic
    would read ``true`` as 1), or None. Booleans are not numbers.
    """
    if not isinstance(table, dict):
        return None
    for name, value in table.items():
        field = model.model_fields.get(name)
        if field is None:
            continue
        key = f"{prefix}.{name}" if prefix else name
        items = value if isinstance(value, list) else [value]
        flat = [v for x in items for v in (x if isinstance(x, list) else [x])]
        if any(isinstance(v, bool) for v in flat) and not _accepts_bool(field.annotation):
            return key
        for nested in _models_in(field.annotation):
            for i, item in enumerate(items):
                where = f"{key}[{i}]" if isinstance(value, list) else key
                found = bool_as_number(nested, item, where)
                if found is not None:
                    return found
    return None


def validate_table(model: type[M], table: dict[str, Any], source: str, prefix: str) -> M:
    """Validate one table; a ``ScenarioError`` names the first problem's key and lists up to
    ``MAX_LISTED`` problems on one line. A boolean where a number belongs is refused
    (pydantic alone would read ``true`` as 1).
    """
    key = bool_as_number(model, table)
    if key is not None:
        raise ScenarioError(
            source, _under(prefix, key), "expected a number, got a boolean (true or false)"
        )
    try:
        return model.model_validate(table)
    except ValidationError as exc:
        # one problem per key: a value every member of a union refuses is one problem
        problems: list[tuple[str, str]] = []
        for where, what in (_describe(e, model, table) for e in exc.errors()):
            if where not in {k for k, _ in problems}:
                problems.append((where, what))
        key, message = problems[0]
        others = [f"{_under(prefix, k)}: {m}" for k, m in problems[1:MAX_LISTED]]
        if len(problems) > MAX_LISTED:
            others.append(f"and {len(problems) - MAX_LISTED} more")
        raise ScenarioError(source, _under(prefix, key), "; ".join([message, *others])) from None


def component(kind: str, table: Any, source: str, prefix: str) -> registry.ComponentTable:
    """Validate a component table ``{kind = NAME, ...}`` against its registered config."""
    if not isinstance(table, dict):
        raise ScenarioError(source, prefix, f"expected a table, got {table!r}")
    name = table.get("kind")
    if name is None:
        raise ScenarioError(
            source,
            f"{prefix}.kind",
            f"required key is missing; one of {', '.join(registry.names(kind))}",
        )
    try:
        cls = registry.lookup(kind, str(name))
    except KeyError as exc:
        raise ScenarioError(source, f"{prefix}.kind", exc.args[0]) from None
    return validate_table(cls, table, source, prefix)


def chain(kind: str, table: dict[str, Any], source: str, prefix: str) -> ChainConfig:
    """Validate a table of named stages (``[sensor.lag] kind = "lag"``) with optional ``order``."""
    stages = {k: v for k, v in table.items() if k != "order"}
    for name, stage in stages.items():
        if not isinstance(stage, dict):
            raise ScenarioError(
                source,
                f"{prefix}.{name}",
                f"expected a stage table with a kind, e.g. [{prefix}.{name}] kind = "
                f"{registry.names(kind)[0]!r} (stages: {', '.join(registry.names(kind))}), "
                f"got {stage!r}",
            )
    order = table.get("order", list(stages))
    if not isinstance(order, list) or sorted(map(str, order)) != sorted(stages):
        raise ScenarioError(
            source,
            f"{prefix}.order",
            f"must list each stage once; stages are {', '.join(stages) or 'none'}, got {order!r}",
        )
    return ChainConfig(
        kind=kind,
        stages=tuple(
            (name, component(kind, stages[name], source, f"{prefix}.{name}")) for name in order
        ),
    )


def sensitivity_values(scenario: Scenario, index: int) -> list[Any]:
    """The values sensitivity table ``index`` sets: its ``values``, or its ``scale`` factors
    times the scenario's own value at the key.

    Raises
    ------
    ScenarioError
        Naming ``sensitivity[index].key`` when a scaled key holds no number.
    """
    table = scenario.sensitivity[index]
    if table.values is not None:
        return list(table.values)
    assert table.scale is not None
    where = f"sensitivity[{index}].key"
    try:
        own = value_at(scenario, table.key)
        return [scaled(own, factor) for factor in table.scale]
    except KeyError:
        raise ScenarioError(
            scenario.source, where, f"{table.key!r}: the scenario has no value there to scale"
        ) from None
    except TypeError:
        raise ScenarioError(
            scenario.source, where, f"{table.key!r}: scale needs a number or a list of numbers"
        ) from None


def sensitivity_cases(scenario: Scenario) -> list[tuple[str, Any, Scenario]]:
    """``(key, value, scenario with key = value)`` for every value of every sensitivity
    table, one key at a time, each validated like ``--set KEY=VALUE``.

    Raises
    ------
    ScenarioError
        Naming the scenario file and ``sensitivity[i].key`` for a value it rejects.
    """
    cases = []
    for i, table in enumerate(scenario.sensitivity):
        for value in sensitivity_values(scenario, i):
            label = f"{scenario.source} sensitivity[{i}] {table.key}={value!r}"
            try:
                raw = with_values(scenario.resolved, {table.key: value}, label)
                case = validate(raw, label, sensitivity=False)
            except ScenarioError as exc:
                where = f"{exc.key}: " if exc.key else ""
                raise ScenarioError(
                    scenario.source,
                    f"sensitivity[{i}].key",
                    f"{table.key}={value!r} is refused: {where}{exc.message}",
                ) from None
            cases.append((table.key, value, case))
    return cases


def _check_tuned(scenario: Scenario) -> None:
    """Every tuned controller of a study gets the same budget."""
    budgets = {
        name: table.tuned.budget
        for name, table in scenario.controllers.items()
        if isinstance(table, registry.ControllerTable) and table.tuned is not None
    }
    if len(set(budgets.values())) > 1:
        name = sorted(budgets)[-1]
        raise ScenarioError(
            scenario.source,
            f"controllers.{name}.tuned.budget",
            f"every tuned controller of a study gets the same budget; got {budgets}",
        )


def inherit_identification(top: ScenarioFile, source: str) -> dict[str, dict[str, Any]]:
    """The controller tables with the scenario-level ``[identification]`` table under each
    one that has an ``identification`` key (the time-delay controllers), the controller's
    own ``identification`` keys overriding it: one key (``identification.margin``) then
    moves every gain identified from the task together.

    Raises
    ------
    ScenarioError
        If ``[identification]`` has an unknown key or a bad value (named under
        ``identification``), or a controller's own ``identification`` is not a table.
    """
    shared = top.identification
    if shared is None:
        return top.controllers
    from trackctl.scenarios.tables.controllers import Identification

    validate_table(Identification, {"duration": 1.0, **shared}, source, "identification")
    out: dict[str, dict[str, Any]] = {}
    for name, table in top.controllers.items():
        try:
            cls = registry.lookup("controller", str(table.get("kind")))
        except KeyError:
            cls = None
        if cls is None or "identification" not in cls.model_fields:
            out[name] = table
            continue
        own = table.get("identification", {})
        if not isinstance(own, dict):
            raise ScenarioError(
                source, f"controllers.{name}.identification", f"expected a table, got {own!r}"
            )
        out[name] = {**table, "identification": {**shared, **own}}
    return out


def validate(raw: dict[str, Any], source: str, sensitivity: bool = True) -> Scenario:
    """Validate a scenario table (after overrides) into a ``Scenario``.

    ``sensitivity`` also checks every sensitivity value (each a scenario of its own).

    Raises
    ------
    ScenarioError
        Naming ``source``, the dotted key and what was expected.
    """
    top = cast(ScenarioFile, validate_table(ScenarioFile, raw, source, ""))
    parts: dict[str, Any] = {
        field: component(kind, getattr(top, field), source, field)
        for field, kind in COMPONENT_TABLES.items()
    }
    for field in CHAIN_TABLES:
        parts[field] = chain(field, getattr(top, field), source, field)
    plant_table = top.plant
    nominal_table = dict(top.nominal)
    if nominal_table.get("kind", plant_table["kind"]) == plant_table["kind"]:
        nominal_table = {**plant_table, **nominal_table}
    parts["nominal"] = component("plant", nominal_table, source, "nominal")
    controllers = {
        name: component("controller", table, source, f"controllers.{name}")
        for name, table in inherit_identification(top, source).items()
    }
    scenario = Scenario(
        source=source,
        resolved=raw,
        name=top.name,
        description=top.description,
        sample_time=top.sample_time,
        plant_step=top.plant_step,
        duration=top.duration,
        seed=top.seed,
        state_bound=top.state_bound,
        error_bound=top.error_bound,
        assumptions=top.assumptions,
        controllers=controllers,
        identification=top.identification,
        metrics=top.metrics,
        study=top.study,
        published=top.published,
        x0=top.x0,
        sensitivity=top.sensitivity,
        **parts,
    )
    _check_tuned(scenario)
    if sensitivity and scenario.sensitivity:
        sensitivity_cases(scenario)
    return scenario


def with_values(raw: dict[str, Any], values: dict[str, Any], label: str) -> dict[str, Any]:
    """A copy of ``raw`` with dotted keys set to values (structured, not TOML text)."""
    out = copy.deepcopy(raw)
    for key, value in values.items():
        set_value(out, key_path(key), value, label)
    return out


def value_at(scenario: Scenario, key: str) -> Any:
    """The validated (SI) value of ``scenario`` at a dotted key, for relative draws."""
    head, *rest = key_path(key)
    if head in ("plant", "nominal", "trajectory"):
        node: Any = getattr(scenario, head).model_dump()
    elif head == "controllers" and rest and rest[0] in scenario.controllers:
        node = scenario.controllers[rest.pop(0)].model_dump()
    elif head in ("sensor", "actuator") and rest:
        stages = dict(getattr(scenario, head).stages)
        if rest[0] not in stages:
            raise KeyError(key)
        node = stages[rest.pop(0)].model_dump()
    else:
        node = scenario.model_dump().get(head)
    for part in rest:
        if not isinstance(node, dict) or part not in node:
            raise KeyError(key)
        node = node[part]
    return node


def scaled(nominal: Any, factor: float) -> Any:
    """``nominal`` (a number or a list of numbers) times ``factor``.

    Raises
    ------
    TypeError
        If ``nominal`` is not a number or a list of numbers.
    """
    if isinstance(nominal, bool) or not isinstance(nominal, int | float | list):
        raise TypeError
    with np.errstate(over="ignore"):  # an overflow is refused when the case is validated
        product = np.asarray(nominal, dtype=float) * factor
    if product.size == 0:  # an empty list scales to itself; validating the case refuses it
        return product.tolist()
    return np.vectorize(lambda x: float(f"{x:.12g}"))(product).tolist()


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; a syntax error becomes a ``ScenarioError`` naming the file."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(str(path), "", "not valid TOML: nested too deeply") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), "", f"not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise ScenarioError(str(path), "", f"cannot be read: {exc.strerror}") from None


def read_set_file(path: Path) -> dict[str, Any]:
    """The dotted keys and values of an override file (``--set-file``: TOML tables of
    scenario keys, as ``trackctl tune`` writes them).
    """
    return flatten_table(read_toml(path))


def load(path: Path, overrides: list[str] | None = None, set_file: Path | None = None) -> Scenario:
    """Read, override and validate the scenario file at ``path``.

    Parameters
    ----------
    path : Path
    overrides : list of str, optional
        ``KEY=VALUE`` overrides (``--set``), applied last.
    set_file : Path, optional
        An override file (``--set-file``), applied before ``overrides``.
    """
    overrides = list(overrides or [])
    source = path.name
    if set_file is not None:
        source += f" --set-file {set_file}"
    source += "".join(f" --set {o}" for o in overrides)
    with scenario_errors(path.name):
        raw = read_toml(path)
        if set_file is not None:
            for key, value in read_set_file(set_file).items():
                set_value(raw, key_path(key), value, f"--set-file {set_file}: {key}")
        raw = apply_overrides(raw, overrides)
    return validate(raw, source)
