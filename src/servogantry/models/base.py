"""Validated, immutable parameter types (SI units throughout)."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from servogantry.errors import ParameterError, describe_value

_HEADER = "invalid parameters:\n  "

MAX_ERRORS, MAX_LINE = 20, 500


def _loc(part: Any) -> str:
    return part if isinstance(part, str) and len(part) <= 60 else describe_value(part, 60)


def _format_errors(cls: type, err: ValidationError) -> str:
    cls_name = cls.__name__
    lines = []
    for item in err.errors()[:MAX_ERRORS]:
        field = ".".join(_loc(p) for p in item["loc"]) or "(model)"
        message = item["msg"][0].lower() + item["msg"][1:]
        if item["type"] in {"value_error", "assertion_error"}:
            message = message.removeprefix("value error, ").removeprefix(_HEADER)
            where = f"{cls_name}.{field}" if item["loc"] else cls_name
            for line in message.splitlines()[:MAX_ERRORS]:
                lines.append(f"{where}: {line.strip()[:MAX_LINE]}")
        elif item["type"] == "extra_forbidden":
            allowed = ", ".join(cls.model_fields)
            shown = describe_value(item["input"])
            lines.append(f"{cls_name}.{field} = {shown}: unknown key; allowed keys: {allowed}")
        elif "input" in item and item["type"] != "missing":
            lines.append(f"{cls_name}.{field} = {describe_value(item['input'])}: {message}")
        else:
            lines.append(f"{cls_name}.{field}: {message[:MAX_LINE]}")
    if err.error_count() > MAX_ERRORS:
        lines.append(f"(and {err.error_count() - MAX_ERRORS} more errors)")
    return _HEADER + "\n  ".join(lines)


class Params(BaseModel):
    """Base of every parameter set: frozen, float64, no unknown fields.

    Validation runs at construction; a bad value raises
    :class:`ParameterError` naming field, value and allowed range.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False)

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ParameterError(_format_errors(type(self), err)) from None

    @model_validator(mode="before")
    @classmethod
    def _lists_to_tuples(cls, data: Any) -> Any:
        # sequences are stored as tuples (immutable); lists from Python or YAML are accepted
        if isinstance(data, dict):
            return {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return data

    @classmethod
    def check_keys(cls, data: dict) -> None:
        """Refuse a mapping with a key that is not a string (``**data`` would raise TypeError)."""
        for bad in data:
            if isinstance(bad, str):
                continue
            raise ParameterError(
                f"{cls.__name__}: key {describe_value(bad, 40)} is a {type(bad).__name__}, not "
                f"a string; allowed keys: {', '.join(cls.model_fields)}"
            )

    def __setattr__(self, name: str, value: Any) -> None:
        raise ParameterError(
            f"{type(self).__name__}.{name}: parameters are immutable; use replace({name}=...)"
        )

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Params:
        """Build from a plain mapping (e.g. parsed YAML), with the same validation."""
        if not isinstance(data, dict):
            raise ParameterError(
                f"{cls.__name__}: expected a mapping of field: value, got {type(data).__name__}"
            )
        cls.check_keys(data)
        return cls(**data)

    def replace(self, **changes: Any) -> Params:
        """Return a validated copy with some fields changed."""
        return type(self)(**{**self.model_dump(), **changes})
