"""Parameter files: fit results as the YAML that ``run --params`` reads."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from servogantry.identification.fitting.report import FitReport
from servogantry.models.base import ParameterError
from servogantry.models.friction import FRICTION_MODELS, LuGre

__all__ = ["EXTRA_FRICTION_TERMS", "parameter_file", "read_parameter_file", "write_parameter_file"]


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


#: Friction terms a fit may write beyond a model's classic fields: the constant
#: offset [N] and the levels for v < 0 [N, N, N s/m] (None or absent: symmetric).
EXTRA_FRICTION_TERMS = ("F0", "Fc_neg", "Fs_neg", "sigma2_neg")


def _installed(fields: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(written, held back)``: the fields the installed model class has, and the others.

    A term the installed friction model does not carry yet (``F0`` and the v < 0
    levels, :data:`EXTRA_FRICTION_TERMS`) stays in the ``identification`` section
    (``friction_terms``) so that ``run --params`` still reads the file; once the
    model has the field, it is written in ``friction``.
    """
    cls = FRICTION_MODELS.get(fields.get("model"))
    if cls is None:
        return dict(fields), {}
    known = set(cls.model_fields) | {"model"}
    return (
        {k: v for k, v in fields.items() if k in known},
        {k: v for k, v in fields.items() if k not in known},
    )


def parameter_file(reports: Sequence[FitReport], base: dict | None = None) -> dict:
    """Merge fit results into a parameter file (``run --params``).

    ``axis`` fields are merged into the base's; a friction of the same model
    is merged field by field, another model replaces it; except that a
    static (Stribeck) result applied to a base LuGre friction updates the
    LuGre's steady-state fields (``Fc, Fs`` rescaled by ``sigma0/beta0``,
    ``vs``, ``sigma2``) and keeps its dynamic ones, and that the plant fit's
    Coulomb term and offset (a ``coulomb_viscous`` friction with ``F0``) only
    fill a file without friction (an existing friction keeps its model; its
    offset is updated). Each report's record goes under
    ``identification.<experiment>``, with every fitted friction term under
    ``friction_terms`` (the friction section holds those the installed model
    class has: :data:`EXTRA_FRICTION_TERMS` once the models carry them).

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

    Raises
    ------
    ParameterError
        A report that is not usable (``report.problems``): no file is made of it.
    """
    doc: dict[str, Any] = {k: v for k, v in (base or {}).items()}
    ident = dict(doc.get("identification") or {})
    for rep in reports:
        if not rep.usable:
            raise ParameterError(
                f"{rep.experiment} fit of {rep.source} is not usable: {'; '.join(rep.problems)}"
            )
        if rep.axis_fields:
            doc["axis"] = {**(doc.get("axis") or {}), **rep.axis_fields}
        new = rep.friction_fields
        record = rep.record()
        if new:
            record["friction_terms"] = dict(new)
            old = doc.get("friction") or {}
            if rep.experiment == "plant" and old:
                keep = dict(old)
                if "F0" in new:
                    keep["F0"] = new["F0"]
                doc["friction"] = keep
            elif new["model"] == "stribeck" and old.get("model") == "lugre":
                lug = LuGre(**{k: v for k, v in old.items() if k in LuGre.model_fields})
                ratio = lug.sigma0 / lug.beta0
                merged = {**old, "vs": new["vs"], "sigma2": new["sigma2"]}
                for k in ("Fc", "Fs", "Fc_neg", "Fs_neg"):
                    if k in new:
                        merged[k] = new[k] * ratio
                for k in ("F0", "sigma2_neg"):
                    if k in new:
                        merged[k] = new[k]
                doc["friction"] = merged
            elif old.get("model") == new["model"]:
                doc["friction"] = {**old, **new}
            else:
                doc["friction"] = dict(new)
            doc["friction"], held = _installed(doc["friction"])
            if held:
                record["friction_held_back"] = sorted(held)
        ident[rep.experiment] = record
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
