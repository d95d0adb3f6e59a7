"""``--set SECTION.FIELD=VALUE``: any model field on the command line, no YAML to write.

``--set axis.M=24.7 --set friction.Fc=30`` sets fields of the parameter file a
command starts from (``--params``, else an empty one): the sections are those of
a parameter file (``axis``, ``friction``, ``nominal_axis``, ``nominal_friction``,
``sensor``, ``disturbance``); the value is read as YAML (safe loader: numbers,
text, ``true``/``false``, ``[1, 2]``). The fields themselves are checked where the
parameter file is, with the same messages.

``--window START,STOP``: a span of a record in seconds (:func:`parse_window`).
"""

from __future__ import annotations

import math

from servogantry.cli.output import fail
from servogantry.errors import ParameterError

__all__ = ["SET_HELP", "apply_settings", "parse_window"]

SET_HELP = (
    "set a model field, SECTION.FIELD=VALUE (repeatable): e.g. axis.M=24.7, friction.Fc=30; "
    "sections axis, friction, nominal_axis, nominal_friction, sensor, disturbance"
)


def apply_settings(raw: dict, settings: list[str] | None, option: str = "--set") -> dict:
    """A copy of the parameter mapping ``raw`` with the ``--set`` entries applied.

    Exits with code 2 and a message for an entry without ``=``, an unknown
    section, a missing field name, or a value that is not YAML.
    """
    from servogantry.models.yaml_safe import load_yaml_text
    from servogantry.simulation.scenario import PARAMETER_FILE_KEYS

    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for entry in settings or []:
        key, eq, text = entry.partition("=")
        section, dot, name = key.strip().partition(".")
        if not eq or not dot or not name.strip():
            fail(f"{option} {entry!r}: write SECTION.FIELD=VALUE, e.g. axis.M=24.7")
        if section not in PARAMETER_FILE_KEYS:
            fail(f"{option} {entry!r}: unknown section {section!r}; the sections are "
                 f"{', '.join(PARAMETER_FILE_KEYS)}")  # fmt: skip
        try:
            value = load_yaml_text(text, f"{option} {key.strip()}")
        except ParameterError as err:
            fail(str(err))
        if isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # every model field is a float or a text
        current = out.get(section)
        if current is not None and not isinstance(current, dict):
            fail(f"{option} {entry!r}: {section} in the parameter file is not a mapping")
        out[section] = {**(current or {}), name.strip(): value}
    return out


def parse_window(text: str, option: str = "--window") -> tuple[float | None, float | None]:
    """``START,STOP`` [s] of ``option`` (an empty side: open end); a usage error otherwise."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        lo, hi = (float(p) if p.strip() else None for p in parts)
    except ValueError:
        fail(f"{option} {text!r}: START,STOP in s, e.g. 0.04,0.2655 (a side may be empty)")
    if any(x is not None and not math.isfinite(x) for x in (lo, hi)) or (
        lo is not None and hi is not None and not lo < hi
    ):
        fail(f"{option} {text!r}: finite START < STOP in s")
    return lo, hi
