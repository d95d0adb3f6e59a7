"""The FMU model of a controller: its generated C pair behind the FMI variables.

Inputs are the simulator's ``measured_position`` and the reference sample
(``reference``, ``reference_velocity``, ``reference_acceleration``); outputs the
``command`` [V], the ``velocity_estimate`` and the controller's logged signals
(the simulator's names); parameters every field of ``<name>_params`` but the
sample periods (the constant ``Ts``, compiled into the derived gains). A
command filter chain generated into the step (``generate(...,
command_filters=...)``) runs inside ``doStep``: ``command`` is the filtered,
clipped command, as the simulator's; its coefficients are fixed in the C
(not FMU parameters).
"""

from __future__ import annotations

from servogantry.codegen.emitter import describe
from servogantry.codegen.fmu.model_description import FmuModel, Variable, unit_of
from servogantry.codegen.generate import KERNEL_MODULES, GeneratedCode, resolve_controller
from servogantry.controllers import velocity

#: Inputs of a controller FMU: (name, C argument of ``<name>_step``, description with unit).
CONTROLLER_INPUTS = (
    ("measured_position", "y_meas", "measured position y at t_k [m] (encoder)"),
    ("reference", "yd", "reference position yd at t_k [m]"),
    ("reference_velocity", "yd_dot", "reference velocity yd' at t_k [m/s]"),
    ("reference_acceleration", "yd_ddot", "reference acceleration yd'' at t_k [m/s^2]"),
)


def _parameter(code: GeneratedCode, field: str, module, ctrl) -> Variable:
    group, _, leaf = field.rpartition(".")
    if field == "u_max":
        after = "the command filter chain" if code.command_filters else "the law"
        doc = f"output clip |u| <= u_max after {after}, as the simulator's amplifier [V], s. 8"
    elif group == "velocity":
        doc = describe(leaf, velocity, ctrl)
    elif group == "initial":
        doc = "initial value of the law state: " + describe(leaf, module, ctrl)
    else:
        doc = describe(leaf, module, ctrl)
    # the initial state is read at initialisation only; the rest may change between steps
    variability = "fixed" if group == "initial" else "tunable"
    return Variable(field, "parameter", variability, unit_of(doc), doc,
                    code.param_value(field), f"m->params.{field}")  # fmt: skip


def _chain_text(code: GeneratedCode) -> str:
    """`` and N command filters (notch, low-pass)`` or nothing."""
    if not code.command_filters:
        return ""
    kinds = ", ".join(f.kind for f in code.command_filters)
    return f" and {len(code.command_filters)} command filter(s) ({kinds})"


def controller_model(code: GeneratedCode, controller, Ts: float) -> FmuModel:
    """The :class:`FmuModel` of a generated controller.

    Parameters
    ----------
    code : GeneratedCode
        The float64 C pair (:func:`servogantry.codegen.generate`).
    controller : Controller or str
        The controller it was generated from (field descriptions).
    Ts : float
        Its control period [s].

    Returns
    -------
    FmuModel
    """
    if code.float32:
        raise ValueError("an FMU exchanges float64 values: generate the controller in float64")
    ctrl = resolve_controller(controller)
    module, _ = KERNEL_MODULES[ctrl.kind]
    p = code.name
    variables = [
        Variable(name, "input", "continuous", unit_of(doc), doc, 0.0, f"m->in[{i}]")
        for i, (name, _, doc) in enumerate(CONTROLLER_INPUTS)
    ]
    chain = "the command filter chain and " if code.command_filters else ""
    variables.append(Variable("command", "output", "discrete", "V",
                              f"command u_k [V] after {chain}the clip, held over "
                              "[t_k, t_k + Ts)", 0.0, "m->state.u"))  # fmt: skip
    variables.append(Variable("velocity_estimate", "output", "discrete", "m/s",
                              "velocity estimate at t_k [m/s], s. 8", 0.0,
                              "m->state.v"))  # fmt: skip
    for s in code.signal_names:
        doc = describe(s, module, ctrl)
        variables.append(Variable(s, "output", "discrete", unit_of(doc), doc, 0.0,
                                  f"m->state.signals.{s}"))  # fmt: skip
    for field in code.param_fields:
        if field.rpartition(".")[2] != "Ts":
            variables.append(_parameter(code, field, module, ctrl))
    variables.append(Variable("Ts", "local", "constant", "s",
                              "sample period [s]: the communication step, compiled into the "
                              "discrete gains", Ts, "m->Ts"))  # fmt: skip
    args = ", ".join(f"m->in[{i}]" for i in range(len(CONTROLLER_INPUTS)))
    steps = "filter chain, " if code.command_filters else ""
    c_model = f"""/* the model: {p}_params, {p}_state and the inputs held over a step */
typedef struct {{
    {p}_params params;
    {p}_state state;
    double in[{len(CONTROLLER_INPUTS)}]; /* y [m], yd [m], yd' [m/s], yd'' [m/s^2] at t_k */
    double Ts;   /* sample period [s] */
}} sg_model;

static void sg_model_defaults(sg_model *m)
{{
    int i;
    m->params = {p}_default_params;
    for (i = 0; i < {len(CONTROLLER_INPUTS)}; ++i) {{
        m->in[i] = 0.0;
    }}
    m->Ts = SG_TS;
    {p}_init(&m->state, &m->params);
}}

/* end of initialisation: the initial law state from the (possibly set) parameters */
static void sg_model_start(sg_model *m) {{ {p}_init(&m->state, &m->params); }}

/* one sample: u_k from the inputs at t_k (estimator, law, {steps}clip) */
static int sg_model_sample(sg_model *m)
{{
    double u = {p}_step(&m->state, &m->params, {args});
    return isfinite(u) ? 0 : 1;
}}
"""
    return FmuModel(
        identifier=p,
        model_name=f"servogantry {ctrl.name} controller",
        description=(
            f"{ctrl.name} controller with its velocity estimator"
            f"{_chain_text(code)} (servogantry codegen): inputs at t_k, doStep(t_k, Ts) "
            "computes the command u_k, held over [t_k, t_k + Ts)"
        ),
        Ts=Ts,
        variables=variables,
        c_model=c_model,
        includes=[f"{p}.h"],
        sources=[f"{p}.c"],
        files={f"{p}.h": code.header, f"{p}.c": code.source},
        record=code.record,
    )
