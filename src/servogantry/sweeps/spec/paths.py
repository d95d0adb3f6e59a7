"""Swept keys: dotted parameter paths checked against the models."""

from __future__ import annotations

import difflib
import types
import typing
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

from servogantry.controllers import CONTROLLERS
from servogantry.models.base import ParameterError
from servogantry.simulation.scenario import GANTRY_FIELDS, Scenario

#: Scenario fields a path may not start with (set elsewhere, or gantry only).
_NOT_SWEPT = ("name", "description", "controllers", "gains", *GANTRY_FIELDS)
#: Tag keys: a different model or trajectory kind is a different scenario file.
_TAGS = {"friction": "model", "nominal_friction": "model", "trajectory": "kind"}
#: Rows' own columns: a swept path may not take these names.
RESERVED_COLUMNS = ("run_id", "scenario", "controller", "sample")


def _accepts_float(annotation: Any) -> bool:
    if annotation is float:
        return True
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        return float in typing.get_args(annotation)
    return False


@dataclass(frozen=True)
class SweptPath:
    """A resolved dotted path: where it points and whether floats are expected."""

    text: str
    parts: tuple[str, ...]
    controller: str | None  # gains.<controller>.* paths: that controller only
    accepts_float: bool
    accepts_int_only: bool


def _walk(obj: BaseModel, parts: tuple[str, ...], key: str) -> Any:
    """Annotation of the field at ``parts`` below the model ``obj``; a whole-number part
    indexes a list of parameter sets (``command_filters.0.frequency_hz``,
    ``dynamics.modes.1.damping_ratio``)."""
    i = 0
    while i < len(parts):
        name = parts[i]
        fields = type(obj).model_fields
        owner = type(obj).__name__
        if name not in fields:
            allowed = [f for f in fields if f not in _NOT_SWEPT]
            hint = difflib.get_close_matches(name, allowed, n=1)
            did = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ParameterError(
                f"{key}: unknown parameter {name!r} of {owner}{did}; allowed: {', '.join(allowed)}"
            )
        value = getattr(obj, name)
        if value is None and name.startswith("nominal_"):
            value = getattr(obj, name.removeprefix("nominal_"))
        if isinstance(value, tuple) and value and isinstance(value[0], BaseModel):
            if i + 1 == len(parts):  # the whole list, as a value (fixed: or a grid of lists)
                return fields[name].annotation
            if not parts[i + 1].isdigit():
                raise ParameterError(
                    f"{key}: {name} is a list of {len(value)} parameter sets; sweep a field of "
                    f"one of them: {name}.<index>.<field>, index 0 to {len(value) - 1}"
                )
            index = int(parts[i + 1])
            if index >= len(value):
                raise ParameterError(
                    f"{key}: {name} has {len(value)} entries; index {index} is beyond it"
                )
            value, name, i = value[index], f"{name}.{index}", i + 1
        last = i == len(parts) - 1
        if last and isinstance(value, BaseModel):
            sub = ", ".join(type(value).model_fields)
            raise ParameterError(
                f"{key}: {name} is a parameter set ({type(value).__name__}); sweep one of its "
                f"fields: {sub}"
            )
        if last:
            return fields[parts[i]].annotation
        if not isinstance(value, BaseModel):
            raise ParameterError(
                f"{key}: {owner}.{name} is a value; it has no field {parts[i + 1]!r}"
            )
        obj = value
        i += 1
    raise AssertionError("unreachable")  # pragma: no cover


def resolve_path(
    text: Any, key: str, scenarios: dict[str, Scenario], controllers: set[str]
) -> SweptPath:
    """Check a dotted path against every scenario (or the controller it names)."""
    if not isinstance(text, str) or not text or any(not p for p in text.split(".")):
        raise ParameterError(f"{key}: {text!r} is not a dotted parameter path like friction.Fs")
    parts = tuple(text.split("."))
    if text in RESERVED_COLUMNS:
        raise ParameterError(f"{key}: {text!r} is a column of its own; not a parameter path")
    roots = [f for f in Scenario.model_fields if f not in _NOT_SWEPT]
    if parts[0] == "gains":
        if len(parts) < 3:
            raise ParameterError(f"{key}: a gain path is gains.<controller>.<field>")
        name = parts[1]
        if name not in CONTROLLERS:
            raise ParameterError(
                f"{key}: controller {name!r} is not one of {', '.join(sorted(CONTROLLERS))}"
            )
        if name not in controllers:
            raise ParameterError(
                f"{key}: controller {name!r} is not in this sweep "
                f"(controllers: {', '.join(sorted(controllers))})"
            )
        annotation = _walk(CONTROLLERS[name](), parts[2:], key)
        return SweptPath(text, parts, name, _accepts_float(annotation), annotation is int)
    if parts[0] not in roots:
        hint = difflib.get_close_matches(parts[0], roots, n=1)
        did = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise ParameterError(
            f"{key}: unknown parameter {parts[0]!r}{did}; a path starts with one of "
            f"{', '.join(roots)}, or is gains.<controller>.<field>"
        )
    if len(parts) == 2 and _TAGS.get(parts[0]) == parts[1]:
        raise ParameterError(
            f"{key}: {text} cannot be swept; to compare {parts[1]}s, list one scenario file "
            "per choice under scenarios:"
        )
    annotations = set()
    for name, sc in scenarios.items():
        try:
            annotations.add(_walk(sc, parts, key))
        except ParameterError as err:
            if len(scenarios) == 1:
                raise
            raise ParameterError(f"{err} (scenario {name})") from None
    annotation = annotations.pop()
    return SweptPath(text, parts, None, _accepts_float(annotation), annotation is int)


def _coerce(path: SweptPath, value: Any) -> Any:
    """YAML integers for float fields become floats (one column type)."""
    if path.accepts_float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value
