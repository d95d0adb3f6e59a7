"""The variables of an FMU and its FMI 2.0 ``modelDescription.xml``.

An :class:`FmuModel` lists the scalar variables of a co-simulation unit (all
``Real``), each with the C lvalue of the instance struct it reads or writes;
:func:`model_description` writes the XML, with every unit declared in
``UnitDefinitions`` (SI base-unit exponents where the unit is a product of
powers of SI units, otherwise the unit name alone).
"""

from __future__ import annotations

import re
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from servogantry.simulation.results import package_version

#: FMI 2 base units and the exponents of the derived units the kernels use.
_BASE = ("kg", "m", "s", "A")
_DERIVED = {
    "kg": (1, 0, 0, 0),
    "m": (0, 1, 0, 0),
    "s": (0, 0, 1, 0),
    "A": (0, 0, 0, 1),
    "N": (1, 1, -2, 0),
    "V": (1, 2, -3, -1),
}
_UNIT = re.compile(r"\[([^\[\]]+)\]")


@dataclass(frozen=True)
class Variable:
    """One ``Real`` scalar variable of an FMU.

    Attributes
    ----------
    name : str
        Structured FMI name (``law.lam``, ``u``).
    causality : str
        ``parameter``, ``input``, ``output`` or ``local``.
    variability : str
        ``constant``, ``fixed``, ``tunable``, ``discrete`` or ``continuous``.
    unit : str
        Unit (``1`` for dimensionless).
    description : str
        Meaning, unit and equation.
    start : float or None
        Start value (None: ``initial="calculated"``).
    c_ref : str
        C lvalue of the value in the model struct ``m`` (``m->params.law.lam``).
    """

    name: str
    causality: str
    variability: str
    unit: str
    description: str
    start: float | None
    c_ref: str


@dataclass
class FmuModel:
    """What the C wrapper and the model description are written from.

    Attributes
    ----------
    identifier : str
        ``modelIdentifier`` (C identifier; name of the shared library).
    model_name : str
        ``modelName``.
    description : str
        One line on what the unit computes and its timing.
    Ts : float
        Sample period [s], the communication step (``DefaultExperiment``).
    variables : list of Variable
        In value-reference order (``valueReference`` = index).
    c_model : str
        C text defining ``sg_model`` (the model struct) and the functions
        ``sg_model_defaults(sg_model *m)``, ``sg_model_start(sg_model *m)`` and
        ``int sg_model_sample(sg_model *m)`` (one sample of Ts; nonzero: failure).
    includes : list of str
        Headers the model text includes.
    sources : list of str
        C files of the model besides the wrapper (for ``SourceFiles``).
    files : dict
        Extra files of ``sources/``: name -> text.
    record : dict
        What it was generated from (JSON-able; written as a comment).
    """

    identifier: str
    model_name: str
    description: str
    Ts: float
    variables: list[Variable]
    c_model: str
    includes: list[str] = field(default_factory=list)
    sources: list[str] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)
    record: dict = field(default_factory=dict)


def unit_of(description: str) -> str:
    """The unit in the first ``[...]`` of a field description (``-`` -> ``1``).

    Parameters
    ----------
    description : str
        E.g. ``"surface slope lambda [1/s], eq. (8)"``.

    Returns
    -------
    str
    """
    match = _UNIT.search(description)
    if match is None:
        raise ValueError(f"no [unit] in the description {description!r}")
    unit = match.group(1).strip()
    return "1" if unit in ("-", "") else unit


def _parse_product(text: str, i: int) -> tuple[list[int] | None, int]:
    """Exponents of the power product in ``text[i:]`` (up to a closing parenthesis).

    Factors are separated by spaces; ``/`` divides by the one factor after it
    (``N s/m``, ``m/(s^2 V)``). None when a factor is not an SI power.
    """
    total, sign = [0, 0, 0, 0], 1
    while i < len(text) and text[i] != ")":
        if text[i] in " /":
            sign = -1 if text[i] == "/" else sign
            i += 1
            continue
        if text[i] == "(":
            term, i = _parse_product(text, i + 1)
            if term is None or text[i : i + 1] != ")":
                return None, i
            i += 1
        else:
            m = re.match(r"[A-Za-z]+|1", text[i:])
            if m is None or (m.group(0) != "1" and m.group(0) not in _DERIVED):
                return None, i
            term = list(_DERIVED.get(m.group(0), (0, 0, 0, 0)))
            i += len(m.group(0))
        power = 1
        if text[i : i + 1] == "^":
            m = re.match(r"\^(-?\d+)(?![\d.(])", text[i:])
            if m is None:
                return None, i
            power, i = int(m.group(1)), i + len(m.group(0))
        total = [a + sign * power * b for a, b in zip(total, term, strict=True)]
        sign = 1
    return total, i


def base_exponents(unit: str) -> dict[str, int] | None:
    """SI base-unit exponents of a unit name, or None if it is not a power product.

    Parameters
    ----------
    unit : str
        E.g. ``"N s/m"``, ``"m/(s^2 V)"``, ``"1"``.

    Returns
    -------
    dict or None
        ``{"kg": 1, "m": -1, ...}`` (nonzero exponents only).
    """
    exponents, end = _parse_product(unit, 0)
    if exponents is None or end != len(unit):
        return None
    return {b: e for b, e in zip(_BASE, exponents, strict=True) if e != 0}


def _number(value: float) -> str:
    return repr(float(value))


def guid(model: FmuModel) -> str:
    """The ``guid`` of ``model``: a UUID of its identifier and record (reproducible)."""
    key = f"servogantry:{model.identifier}:{model.Ts!r}:{model.record!r}"
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, key)) + "}"


def model_description(model: FmuModel) -> str:
    """The FMI 2.0 co-simulation ``modelDescription.xml`` of ``model``.

    Parameters
    ----------
    model : FmuModel
        The unit.

    Returns
    -------
    str
        UTF-8 XML text.
    """
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": model.model_name,
        "guid": guid(model),
        "description": model.description,
        "generationTool": f"servogantry {package_version()}",
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })  # fmt: skip
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model.identifier,
        "canHandleVariableCommunicationStepSize": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false",
    })  # fmt: skip
    files = ET.SubElement(cs, "SourceFiles")
    for name in (f"{model.identifier}_fmi2.c", *model.sources):
        ET.SubElement(files, "File", {"name": name})
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in model.variables}):
        element = ET.SubElement(units, "Unit", {"name": unit})
        exponents = base_exponents(unit)
        if exponents is not None:
            ET.SubElement(element, "BaseUnit", {k: str(e) for k, e in exponents.items()})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": _number(model.Ts)})
    variables = ET.SubElement(root, "ModelVariables")
    outputs = []
    initial_unknowns = []
    for vr, v in enumerate(model.variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}  # fmt: skip
        real = {"unit": v.unit}
        if v.start is None:
            attrs["initial"] = "calculated"
            initial_unknowns.append(vr + 1)
        else:
            if v.causality in ("output", "local") and v.variability != "constant":
                attrs["initial"] = "exact"
            real["start"] = _number(v.start)
        if v.causality == "output":
            outputs.append(vr + 1)
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        ET.SubElement(sv, "Real", real)
    structure = ET.SubElement(root, "ModelStructure")
    if outputs:
        out = ET.SubElement(structure, "Outputs")
        for index in outputs:
            # the outputs change only in doStep: no direct feed-through of the inputs
            ET.SubElement(out, "Unknown", {"index": str(index), "dependencies": ""})
    if initial_unknowns:
        init = ET.SubElement(structure, "InitialUnknowns")
        for index in initial_unknowns:
            ET.SubElement(init, "Unknown", {"index": str(index)})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
