"""The FMI 3.0 functions of the glue that do not depend on the model (C text).

Get/set calls on the other variable types (the FMUs have only ``Float64``
variables: zero references is fine, any other is ``fmi3Error``), the FMU state
as a copy of the instance (no serialization), and the functions of features a
synchronous co-simulation unit without event mode, clocks or derivatives does
not have, and of the other interface types (model exchange, scheduled
execution): each returns ``fmi3Error`` with a message naming it. Included by
:func:`servogantry.codegen.fmu.wrapper3.wrapper3_source`.
"""

from __future__ import annotations

#: Variable types other than ``Float64`` with the common get/set signature.
_TYPES = ("Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
          "Boolean", "String")  # fmt: skip

_VRS = ("const fmi3ValueReference valueReferences[]", "size_t nValueReferences")

_DERIVATIVE = ("const fmi3ValueReference unknowns[]", "size_t nUnknowns",
               "const fmi3ValueReference knowns[]", "size_t nKnowns", "const fmi3Float64 seed[]",
               "size_t nSeed", "fmi3Float64 sensitivity[]", "size_t nSensitivity")  # fmt: skip

#: (function, parameters after the instance, why it fails).
_ERRORS = (
    ("fmi3EnterEventMode", (), "no event mode (hasEventMode = false)"),
    ("fmi3EnterStepMode", (), "the unit is in step mode after initialization (no event mode)"),
    ("fmi3GetNumberOfVariableDependencies",
     ("fmi3ValueReference valueReference", "size_t *nDependencies"),
     "not provided (providesPerElementDependencies = false)"),
    ("fmi3GetVariableDependencies",
     ("fmi3ValueReference dependent", "size_t elementIndicesOfDependent[]",
      "fmi3ValueReference independents[]", "size_t elementIndicesOfIndependents[]",
      "fmi3DependencyKind dependencyKinds[]", "size_t nDependencies"),
     "not provided (providesPerElementDependencies = false)"),
    ("fmi3SerializedFMUStateSize", ("fmi3FMUState FMUState", "size_t *size"), "not supported"),
    ("fmi3SerializeFMUState",
     ("fmi3FMUState FMUState", "fmi3Byte serializedState[]", "size_t size"), "not supported"),
    ("fmi3DeserializeFMUState",
     ("const fmi3Byte serializedState[]", "size_t size", "fmi3FMUState *FMUState"),
     "not supported"),
    *((name, _DERIVATIVE, "not provided")
      for name in ("fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative")),
    ("fmi3EnterConfigurationMode", (), "the unit has no structural parameters"),
    ("fmi3ExitConfigurationMode", (), "the unit has no structural parameters"),
    ("fmi3GetIntervalDecimal",
     (*_VRS, "fmi3Float64 intervals[]", "fmi3IntervalQualifier qualifiers[]"), "no clocks"),
    ("fmi3GetIntervalFraction",
     (*_VRS, "fmi3UInt64 counters[]", "fmi3UInt64 resolutions[]",
      "fmi3IntervalQualifier qualifiers[]"), "no clocks"),
    ("fmi3GetShiftDecimal", (*_VRS, "fmi3Float64 shifts[]"), "no clocks"),
    ("fmi3GetShiftFraction", (*_VRS, "fmi3UInt64 counters[]", "fmi3UInt64 resolutions[]"),
     "no clocks"),
    ("fmi3SetIntervalDecimal", (*_VRS, "const fmi3Float64 intervals[]"), "no clocks"),
    ("fmi3SetIntervalFraction",
     (*_VRS, "const fmi3UInt64 counters[]", "const fmi3UInt64 resolutions[]"), "no clocks"),
    ("fmi3SetShiftDecimal", (*_VRS, "const fmi3Float64 shifts[]"), "no clocks"),
    ("fmi3SetShiftFraction",
     (*_VRS, "const fmi3UInt64 counters[]", "const fmi3UInt64 resolutions[]"), "no clocks"),
    ("fmi3EvaluateDiscreteStates", (), "no event mode"),
    ("fmi3UpdateDiscreteStates",
     ("fmi3Boolean *discreteStatesNeedUpdate", "fmi3Boolean *terminateSimulation",
      "fmi3Boolean *nominalsOfContinuousStatesChanged",
      "fmi3Boolean *valuesOfContinuousStatesChanged", "fmi3Boolean *nextEventTimeDefined",
      "fmi3Float64 *nextEventTime"), "no event mode"),
    # model exchange
    ("fmi3EnterContinuousTimeMode", (), "co-simulation only"),
    ("fmi3CompletedIntegratorStep",
     ("fmi3Boolean noSetFMUStatePriorToCurrentPoint", "fmi3Boolean *enterEventMode",
      "fmi3Boolean *terminateSimulation"), "co-simulation only"),
    ("fmi3SetTime", ("fmi3Float64 time",), "co-simulation only"),
    ("fmi3SetContinuousStates", ("const fmi3Float64 continuousStates[]",
                                 "size_t nContinuousStates"), "co-simulation only"),
    ("fmi3GetContinuousStateDerivatives", ("fmi3Float64 derivatives[]",
                                           "size_t nContinuousStates"), "co-simulation only"),
    ("fmi3GetEventIndicators", ("fmi3Float64 eventIndicators[]", "size_t nEventIndicators"),
     "co-simulation only"),
    ("fmi3GetContinuousStates", ("fmi3Float64 continuousStates[]", "size_t nContinuousStates"),
     "co-simulation only"),
    ("fmi3GetNominalsOfContinuousStates", ("fmi3Float64 nominals[]",
                                           "size_t nContinuousStates"), "co-simulation only"),
    ("fmi3GetNumberOfEventIndicators", ("size_t *nEventIndicators",), "co-simulation only"),
    ("fmi3GetNumberOfContinuousStates", ("size_t *nContinuousStates",), "co-simulation only"),
    # scheduled execution
    ("fmi3ActivateModelPartition",
     ("fmi3ValueReference clockReference", "fmi3Float64 activationTime"), "co-simulation only"),
)  # fmt: skip


def _name(parameter: str) -> str:
    return parameter.split()[-1].lstrip("*").split("[")[0]


def _function(name: str, params: tuple[str, ...], body: str) -> str:
    args = ",\n    ".join(("fmi3Instance instance", *params))
    used = ("nValueReferences",) if "sg_no_variables" in body else ()
    unused = "".join(f"    (void){_name(p)};\n" for p in params if _name(p) not in used)
    return f"fmi3Status {name}(\n    {args})\n{{\n{unused}    {body}\n}}\n\n"


def _typed(kind: str, type_name: str) -> str:
    const = "const " if kind == "Set" else ""
    name = f"fmi3{kind}{type_name}"
    params = (*_VRS, f"{const}fmi3{type_name} values[]", "size_t nValues")
    body = (
        f'return sg_no_variables(instance, nValueReferences, "{name}: no {type_name} variables");'
    )
    return _function(name, params, body)


def _stubs() -> str:
    parts = [_typed(kind, t) for kind in ("Get", "Set") for t in _TYPES]
    for kind, const in (("Get", ""), ("Set", "const ")):
        name = f"fmi3{kind}Binary"
        sizes = f"{const}size_t valueSizes[]"
        params = (*_VRS, sizes, f"{const}fmi3Binary values[]", "size_t nValues")
        body = f'return sg_no_variables(instance, nValueReferences, "{name}: no Binary variables");'
        parts.append(_function(name, params, body))
        name = f"fmi3{kind}Clock"
        body = f'return sg_no_variables(instance, nValueReferences, "{name}: no Clock variables");'
        parts.append(_function(name, (*_VRS, f"{const}fmi3Clock values[]"), body))
    parts.append(_function(
        "fmi3GetOutputDerivatives",
        (*_VRS, "const fmi3Int32 orders[]", "fmi3Float64 values[]", "size_t nValues"),
        'return sg_no_variables(instance, nValueReferences, '
        '"fmi3GetOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)");'))  # fmt: skip
    for name, params, why in _ERRORS:
        parts.append(_function(name, params, f'return sg_error(instance, "{name}: {why}");'))
    return "".join(parts)


_STATE = r"""/* ---- FMU state: a copy of the instance ---- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    sg_instance *c = (sg_instance *)instance;
    sg_instance *copy = (sg_instance *)*FMUState;
    if (copy == NULL) {
        copy = (sg_instance *)malloc(sizeof(sg_instance));
        if (copy == NULL) {
            return sg_error(instance, "fmi3GetFMUState: out of memory");
        }
    }
    *copy = *c;
    copy->name = NULL; /* the state does not own the instance name */
    *FMUState = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    sg_instance *c = (sg_instance *)instance;
    const sg_instance *saved = (const sg_instance *)FMUState;
    if (saved == NULL) {
        return sg_error(instance, "fmi3SetFMUState: no state");
    }
    c->phase = saved->phase;
    c->time = saved->time;
    c->model = saved->model;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)instance;
    if (FMUState != NULL && *FMUState != NULL) {
        free(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}

"""

#: C text of the model-independent FMI 3 functions.
FMI3_STUBS = _STATE + _stubs()
