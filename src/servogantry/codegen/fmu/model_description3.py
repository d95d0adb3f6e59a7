"""The FMI 3.0 ``modelDescription.xml`` and ``sources/buildDescription.xml`` of an FMU.

The variables are those of the FMI 2 unit (:class:`FmuModel`), as ``Float64``
elements with the same value references, units and descriptions, plus the
independent variable ``time`` that FMI 3 requires (value reference
:func:`time_reference`, after the model's variables). The units are declared in
``UnitDefinitions`` as for FMI 2; ``ModelStructure`` lists the outputs (no
direct feed-through: they change only in ``fmi3DoStep``) and the initial
unknowns by value reference.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from servogantry.codegen.fmu.model_description import FmuModel, _number, base_exponents, guid
from servogantry.simulation.results import package_version

#: Name and description of the independent variable of an FMI 3 unit.
TIME_NAME = "time"
TIME_DESCRIPTION = "simulation time t: the last communication point reached [s]"


def time_reference(model: FmuModel) -> int:
    """Value reference of the independent variable ``time`` (after the model's variables)."""
    return len(model.variables)


def wrapper3_name(model: FmuModel) -> str:
    """File name of the FMI 3 glue in ``sources/``."""
    return f"{model.identifier}_fmi3.c"


def _xml(root: ET.Element) -> str:
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def model_description3(model: FmuModel) -> str:
    """The FMI 3.0 co-simulation ``modelDescription.xml`` of ``model``.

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
        "fmiVersion": "3.0",
        "modelName": model.model_name,
        "instantiationToken": guid(model),
        "description": model.description,
        "generationTool": f"servogantry {package_version()}",
        "variableNamingConvention": "structured",
    })  # fmt: skip
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model.identifier,
        "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "false",
        "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false",
        "canHandleVariableCommunicationStepSize": "false",
        "fixedInternalStepSize": _number(model.Ts),
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
    })  # fmt: skip
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in model.variables} | {"s"}):
        element = ET.SubElement(units, "Unit", {"name": unit})
        exponents = base_exponents(unit)
        if exponents is not None:
            ET.SubElement(element, "BaseUnit", {k: str(e) for k, e in exponents.items()})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": _number(model.Ts)})
    variables = ET.SubElement(root, "ModelVariables")
    outputs, initial_unknowns = [], []
    for vr, v in enumerate(model.variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}  # fmt: skip
        if v.start is None:
            attrs["initial"] = "calculated"
            initial_unknowns.append(vr)
        else:
            if v.causality in ("output", "local") and v.variability != "constant":
                attrs["initial"] = "exact"
            attrs["start"] = _number(v.start)
        attrs["unit"] = v.unit
        if v.causality == "output":
            outputs.append(vr)
        ET.SubElement(variables, "Float64", attrs)
    ET.SubElement(variables, "Float64", {
        "name": TIME_NAME,
        "valueReference": str(time_reference(model)),
        "description": TIME_DESCRIPTION,
        "causality": "independent",
        "variability": "continuous",
        "unit": "s",
    })  # fmt: skip
    structure = ET.SubElement(root, "ModelStructure")
    for vr in outputs:
        # the outputs change only in doStep: no direct feed-through of the inputs
        ET.SubElement(structure, "Output", {"valueReference": str(vr), "dependencies": ""})
    for vr in initial_unknowns:
        ET.SubElement(structure, "InitialUnknown", {"valueReference": str(vr)})
    return _xml(root)


def build_description3(model: FmuModel) -> str:
    """``sources/buildDescription.xml``: the C files of the unit and how to compile them.

    Parameters
    ----------
    model : FmuModel
        The unit.

    Returns
    -------
    str
        UTF-8 XML text.
    """
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model.identifier})
    files = ET.SubElement(config, "SourceFileSet", {
        "language": "C99", "compilerOptions": "-std=c99 -O2 -ffp-contract=off"})  # fmt: skip
    for name in (wrapper3_name(model), *model.sources):
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.SubElement(files, "IncludeDirectory", {"name": "."})
    ET.SubElement(config, "Library", {"name": "m", "description": "C math library (-lm)"})
    return _xml(root)
