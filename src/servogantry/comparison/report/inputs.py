"""What the report reads of a run folder, checked before any of it is used."""

from __future__ import annotations

import json
from pathlib import Path

from servogantry.models.base import ParameterError
from servogantry.models.files import read_text_file


class ReportSourceError(Exception):
    """The given path is not a run folder, a sweep result or an identification output."""


#: Layout versions of metrics.json the report reads (2: before statuses and verdicts).
METRICS_VERSIONS = (2, 3)
#: Fields of each run the report reads, and their JSON types.
_RUN_FIELDS = {"controller": str, "axis": str, "status": str, "Ts": (int, float),
               "duration": (int, float), "steady_window": list, "metrics": dict,
               "controller_parameters": dict}  # fmt: skip


def read_metrics(path: Path) -> dict:
    """``metrics.json`` read and checked for what the report uses: a clear
    :class:`ReportSourceError` naming the field for a corrupt or mistyped file."""
    try:
        doc = json.loads(read_text_file(path, "metrics.json"))
    except json.JSONDecodeError as err:
        raise ReportSourceError(f"{path}: not valid JSON: {err}") from None
    except ParameterError as err:
        raise ReportSourceError(str(err)) from None

    def bad(where: str, what: str) -> ReportSourceError:
        return ReportSourceError(f"{path}: {where}: {what} (a metrics.json of servogantry run)")

    if not isinstance(doc, dict) or doc.get("schema") != "servogantry-metrics":
        raise bad("schema", "not 'servogantry-metrics': not a servogantry metrics.json")
    if doc.get("schema_version") not in METRICS_VERSIONS:
        raise bad("schema_version", f"{doc.get('schema_version')!r}, this report reads "
                                    f"{' and '.join(map(str, METRICS_VERSIONS))}")  # fmt: skip
    for key, kind in (("runs", list), ("units", dict), ("scenario", dict),
                      ("gains_source", str), ("protocol", str), ("servogantry_version", str),
                      ("created", str)):  # fmt: skip
        if not isinstance(doc.get(key), kind):
            raise bad(key, f"missing or not a JSON {kind.__name__}")
    for key, unit in doc["units"].items():
        if not isinstance(unit, str):
            raise bad(f"units.{key}", f"{unit!r} is not a unit (a string)")
    if not doc["runs"]:
        raise bad("runs", "empty: no run to report")
    for i, run in enumerate(doc["runs"]):
        if not isinstance(run, dict):
            raise bad(f"runs[{i}]", "not an object")
        for key, kind in _RUN_FIELDS.items():
            if not isinstance(run.get(key), kind) or isinstance(run.get(key), bool):
                raise bad(f"runs[{i}].{key}", "missing or of the wrong type")
        for key, value in run["metrics"].items():
            if not _number_or_null(value):
                raise bad(f"runs[{i}].metrics.{key}", f"{value!r} is not a number or null")
        window = run["steady_window"]
        if len(window) != 2 or not all(_number_or_null(t) and t is not None for t in window):
            raise bad(f"runs[{i}].steady_window", f"{window!r} is not [start, end] in seconds")
        moves = run.get("moves", [])
        if not isinstance(moves, list):
            raise bad(f"runs[{i}].moves", "not a JSON list")
        for j, move in enumerate(moves):
            _fields(bad, f"runs[{i}].moves[{j}]", move, MOVE_FIELDS)
    for key in ("name", "sha256", "definition"):
        if not isinstance(doc["scenario"].get(key), str):
            raise bad(f"scenario.{key}", "missing or not a string")
    for key, kind in (("warnings", list), ("command", list), ("verdict", dict)):
        if key in doc and not isinstance(doc[key], kind):
            raise bad(key, f"not a JSON {kind.__name__}")
    for key in ("warnings", "command"):
        if not all(isinstance(item, str) for item in doc.get(key, [])):
            raise bad(key, "a list of strings expected")
    contour = doc.get("contour", [])
    if not isinstance(contour, list):
        raise bad("contour", "not a JSON list")
    for j, entry in enumerate(contour):
        if not (isinstance(entry, dict) and isinstance(entry.get("controller"), str)
                and isinstance(entry.get("status"), str)
                and isinstance(entry.get("metrics"), dict)):  # fmt: skip
            raise bad(f"contour[{j}]", "controller, status and metrics expected")
        _fields(bad, f"contour[{j}].metrics", entry["metrics"], CONTOUR_FIELDS)
    return doc


#: Fields of each move (``runs[].moves[]``) the report shows.
MOVE_FIELDS = ("end", "from", "to", "band", "settling_time", "overshoot", "overshoot_percent")
#: Fields of each controller's contour metrics the report shows.
CONTOUR_FIELDS = ("contour_rms", "contour_max", "reversal_peak")


def _number_or_null(value) -> bool:
    return value is None or (not isinstance(value, bool) and isinstance(value, int | float))


def _fields(bad, where: str, entry, names: tuple[str, ...]) -> None:
    """``entry`` is an object holding each of ``names``, a number or null."""
    if not isinstance(entry, dict):
        raise bad(where, "not an object")
    for name in names:
        if name not in entry or not _number_or_null(entry[name]):
            raise bad(f"{where}.{name}", "missing, or not a number or null")
