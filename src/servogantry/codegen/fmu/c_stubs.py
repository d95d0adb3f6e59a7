"""The FMI 2.0 functions of the glue that do not depend on the model (C text).

Calls on other variable types (the FMUs have only ``Real`` variables), the
FMU state as a copy of the instance (no serialization), and the status and
derivative queries a synchronous co-simulation unit does not provide.
Included by :func:`servogantry.codegen.fmu.wrapper.wrapper_source`.
"""

FMI2_STUBS = r"""static fmi2Status sg_no_variables(fmi2Component comp, size_t nvr, fmi2String what)
{
    return nvr == 0 ? fmi2OK : sg_error((sg_instance *)comp, what);
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2GetInteger: the FMU has no Integer variables");
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)vr;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2SetInteger: the FMU has no Integer variables");
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2GetBoolean: the FMU has no Boolean variables");
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2SetBoolean: the FMU has no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2GetString: the FMU has no String variables");
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2SetString: the FMU has no String variables");
}

/* ---- FMU state: a copy of the instance ---- */

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    sg_instance *c = (sg_instance *)comp;
    sg_instance *copy = (sg_instance *)*state;
    if (copy == NULL) {
        copy = (sg_instance *)c->functions.allocateMemory(1, sizeof(sg_instance));
        if (copy == NULL) {
            return sg_error(c, "fmi2GetFMUstate: out of memory");
        }
    }
    *copy = *c;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    sg_instance *c = (sg_instance *)comp;
    const sg_instance *saved = (const sg_instance *)state;
    if (saved == NULL) {
        return sg_error(c, "fmi2SetFMUstate: no state");
    }
    c->phase = saved->phase;
    c->time = saved->time;
    c->model = saved->model;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    sg_instance *c = (sg_instance *)comp;
    if (state != NULL && *state != NULL) {
        c->functions.freeMemory(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    (void)state;
    (void)size;
    return sg_error((sg_instance *)comp, "fmi2SerializedFMUstateSize: not supported");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size)
{
    (void)state;
    (void)bytes;
    (void)size;
    return sg_error((sg_instance *)comp, "fmi2SerializeFMUstate: not supported");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    (void)bytes;
    (void)size;
    (void)state;
    return sg_error((sg_instance *)comp, "fmi2DeSerializeFMUstate: not supported");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown;
    (void)nUnknown;
    (void)vKnown;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return sg_error((sg_instance *)comp, "fmi2GetDirectionalDerivative: not provided");
}

/* ---- co-simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2SetRealInputDerivatives: inputs are sampled, "
                                      "derivatives are not used (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr;
    (void)order;
    (void)value;
    return sg_no_variables(comp, nvr, "fmi2GetRealOutputDerivatives: not provided");
}

fmi2Status fmi2CancelStep(fmi2Component comp)
{
    return sg_error((sg_instance *)comp, "fmi2CancelStep: doStep never runs asynchronously");
}

static fmi2Status sg_no_status(fmi2Component comp, fmi2String what)
{
    return sg_error((sg_instance *)comp, what);
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return sg_no_status(comp, "fmi2GetStatus: doStep is synchronous, no pending status");
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value)
{
    if (s == fmi2LastSuccessfulTime) {
        *value = ((sg_instance *)comp)->time;
        return fmi2OK;
    }
    return sg_no_status(comp, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return sg_no_status(comp, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)s;
    (void)value;
    return sg_no_status(comp, "fmi2GetBooleanStatus: no boolean status");
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return sg_no_status(comp, "fmi2GetStringStatus: no string status");
}
"""
