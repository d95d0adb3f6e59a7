"""Parameter files: fit results as the YAML that ``run --params`` reads."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from servogantry.identification.fitting.report import FitReport
from servogantry.models.friction import LuGre

__all__ = ["parameter_file", "read_parameter_file", "write_parameter_file"]


def _plain(obj: Any) -> Any:
    """Plain Python scalars and containers (YAML-safe, floats stay floats)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj  # inf and nan are YAML floats too (.inf, .nan)


def read_parameter_file(path: str | Path) -> dict:
    """Read a parameter file as a plain mapping (safe YAML).

    Parameters
    ----------
    path : str or Path
        YAML parameter file.

    Returns
    -------
    dict
        Its top-level mapping (empty for an empty file).

    Raises
    ------
    ParameterError
        Unreadable file, invalid YAML, or a top level that is not a mapping.
    """
    from servogantry.simulation.scenario import read_yaml_mapping

    return read_yaml_mapping(Path(path), "parameter file")


def parameter_file(reports: Sequence[FitReport], base: dict | None = None) -> dict:
    """Merge fit results into a parameter file (``run --params``).

    ``axis`` fields are merged into the base's; a friction of the same model
    is merged field by field, another model replaces it; except that a
    static (Stribeck) result applied to a base LuGre friction updates the
    LuGre's steady-state fields (``Fc, Fs`` rescaled by ``sigma0/beta0``,
    ``vs``, ``sigma2``) and keeps its dynamic ones. Each report's record
    goes under ``identification.<experiment>``.

    Parameters
    ----------
    reports : sequence of FitReport
        Applied in order.
    base : dict, optional
        An existing parameter file (parsed YAML) to update.

    Returns
    -------
    dict
        Keys ``axis``, ``friction`` (when fitted) and ``identification``.
    """
    doc: dict[str, Any] = {k: v for k, v in (base or {}).items()}
    ident = dict(doc.get("identification") or {})
    for rep in reports:
        if rep.axis_fields:
            doc["axis"] = {**(doc.get("axis") or {}), **rep.axis_fields}
        new = rep.friction_fields
        if new:
            old = doc.get("friction") or {}
            if new["model"] == "stribeck" and old.get("model") == "lugre":
                lug = LuGre(**{k: v for k, v in old.items() if k != "model"})
                ratio = lug.sigma0 / lug.beta0
                doc["friction"] = {
                    **old,
                    "Fc": new["Fc"] * ratio,
                    "Fs": new["Fs"] * ratio,
                    "vs": new["vs"],
                    "sigma2": new["sigma2"],
                }
            elif old.get("model") == new["model"]:
                doc["friction"] = {**old, **new}
            else:
                doc["friction"] = dict(new)
        ident[rep.experiment] = rep.record()
    doc["identification"] = ident
    return _plain(doc)


def write_parameter_file(
    path: str | Path, reports: Sequence[FitReport], base: dict | None = None
) -> Path:
    """Write :func:`parameter_file` as YAML (``yaml.safe_dump``).

    Floats are written so that YAML reads them back as floats.

    Parameters
    ----------
    path : str or Path
        Output ``.yaml`` file.
    reports : sequence of FitReport
        Fit results, applied in order.
    base : dict, optional
        An existing parameter file to update.

    Returns
    -------
    Path
    """
    path = Path(path)
    doc = parameter_file(reports, base)
    header = "# servogantry parameter file (servogantry identify); use with --params\n"
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False))
    return path
