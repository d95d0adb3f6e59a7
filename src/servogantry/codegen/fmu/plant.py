"""The FMU model of the plant: one axis, eqs. (1)-(6), with its friction model.

The friction rate and force (``friction_state_rate``, ``friction_force`` of
:mod:`servogantry.models.friction`, LuGre and the other packed models) are
translated from the simulator's numba source. The integration loop is
written here in C because the translator refuses loops: the simulator's
classic RK4 (``Integrator(method="rk4")``, :func:`~servogantry.models.plant.
plant_step_rk4`) with the same sub-step rule (:func:`~servogantry.simulation.
engine.integrator.minimum_substeps`, then more at speed as
:func:`~servogantry.models.plant.substep_count`), operation for operation.

Inputs ``command`` u [V] (clipped at ``axis.u_max`` as the amplifier) and
``disturbance`` d [N], held over each sample (zero-order hold); outputs the
true ``position``, ``velocity``, bristle deflection ``z`` and ``friction_force``.
"""

from __future__ import annotations

from servogantry.codegen.fmu.model_description import FmuModel, Variable, unit_of
from servogantry.codegen.translate import REAL, Scalar, Struct, Translator
from servogantry.models import friction as friction_module
from servogantry.models.friction import DYNAMIC, FrictionModel
from servogantry.models.parameters import Axis
from servogantry.models.plant import MAX_SUBSTEPS
from servogantry.simulation.engine.integrator import Integrator
from servogantry.simulation.results import package_version

#: The packed friction layout of :mod:`servogantry.models.friction`, documented.
FRICTION_FIELDS = (
    ("kind", "model family: 0 dynamic (LuGre, Dahl), 1 static map [-]"),
    ("sigma0", "bristle stiffness, state eq. [N/m], eq. (4)"),
    ("beta0", "bristle stiffness, force [N/m], eq. (5)"),
    ("beta1", "bristle damping [N s/m], eq. (5)"),
    ("Fc", "Coulomb level [N], eq. (6)"),
    ("Fs", "stiction level [N], eq. (6)"),
    ("vs", "Stribeck velocity [m/s], eq. (6)"),
    ("sigma2", "viscous friction [N s/m], eq. (5)"),
)
AXIS_FIELDS = ("M", "C", "K", "K_F", "K_u", "u_max")
INITIAL_FIELDS = (
    ("x1", "initial position [m]"),
    ("x2", "initial velocity [m/s]"),
    ("z", "initial bristle deflection [m]"),
)


def _translate_friction() -> tuple[str, str, str, str]:
    """C of the friction functions; the calls of rate, force and g."""
    t = Translator("plant")
    fp = Struct("plant_friction_params", tuple(n for n, _ in FRICTION_FIELDS))
    real = Scalar(REAL)
    rate = t.function(friction_module.friction_state_rate, {"v": real, "z": real, "fp": fp})
    force = t.function(friction_module.friction_force,
                       {"v": real, "z": real, "zdot": real, "fp": fp})  # fmt: skip
    g = t.function(friction_module.stribeck_g, {"v": real, "fp": fp})
    text = "\n".join([
        *(f"#define {k} {v}" for k, v in t.defines.items()),
        *t.helper_definitions(),
        *(f.code for f in t.functions.values()),
    ])  # fmt: skip
    fpc = "&m->friction"
    return (
        text,
        rate.call({"v": "x2", "z": "z", "fp": fpc}),
        force.call({"v": "x2", "z": "z", "zdot": "zdot", "fp": fpc}),
        g.call({"v": "m->x[1]", "fp": fpc}),
    )


def _c_model(defaults: list[Variable]) -> str:
    friction_c, rate, force, g = _translate_friction()
    axis_fields = "".join(f"    double {n};\n" for n in AXIS_FIELDS)
    friction_fields = "".join(f"    double {n};\n" for n, _ in FRICTION_FIELDS)
    slope = "m->axis.K_F * m->axis.K_u"
    return f"""/* the plant (servogantry {package_version()}): eqs. (1)-(2), friction (4)-(6) */
typedef struct {{
{axis_fields}}} plant_axis_params;

typedef struct {{
{friction_fields}}} plant_friction_params;

#define SG_MAX_SUBSTEPS {MAX_SUBSTEPS}.0

typedef struct {{
    plant_axis_params axis;
    plant_friction_params friction;
    double substeps;      /* RK4 sub-steps per sample (minimum) [1] */
    double max_rate_step; /* bound on the LuGre rate times the sub-step [1] */
    double initial[3];    /* x1 [m], x2 [m/s], z [m] at the start */
    double command;       /* u [V], held over the sample */
    double disturbance;   /* d [N], held over the sample */
    double x[3];          /* x1 [m], x2 [m/s], z [m] */
    double friction_force; /* F_f at the current state [N] */
    double n_min;         /* sub-steps per sample from the bristle mode */
    double Ts;            /* sample period [s] */
}} sg_model;

/* translated from servogantry.models.friction */
{friction_c}
/* eqs. (2), (4): (x1', x2', z') as servogantry.models.plant.plant_slopes, d held */
static void plant_slopes(const sg_model *m, double x1, double x2, double z, double force,
                         double *d1, double *d2, double *d3)
{{
    double zdot = {rate};
    double ff = {force};
    *d1 = x2;
    *d2 = (force - m->axis.C * x2 - m->axis.K * x1 - ff + m->disturbance) / m->axis.M;
    *d3 = zdot;
}}

static void plant_outputs(sg_model *m)
{{
    double x2 = m->x[1];
    double z = m->x[2];
    double zdot = {rate};
    m->friction_force = {force};
}}

/* simulation.engine.integrator.minimum_substeps: the sticking bristle mode */
static double plant_minimum_substeps(const sg_model *m)
{{
    double rate, steps;
    if (m->friction.kind != PLANT_FRICTION_DYNAMIC || m->max_rate_step == 0.0) {{
        return m->substeps;
    }}
    rate = sqrt(m->friction.beta0 / m->axis.M);
    steps = (m->friction.beta1 + m->friction.sigma2 + m->axis.C) / m->axis.M;
    rate = steps > rate ? steps : rate;
    steps = rate * SG_TS / m->max_rate_step;
    if (!(steps <= SG_MAX_SUBSTEPS)) {{
        steps = SG_MAX_SUBSTEPS;
    }}
    steps = ceil(steps);
    return steps > m->substeps ? steps : m->substeps;
}}

static void sg_model_defaults(sg_model *m)
{{
{"".join(f"    {v.c_ref} = {v.start!r};{chr(10)}" for v in defaults)}    m->command = 0.0;
    m->disturbance = 0.0;
    m->Ts = SG_TS;
    m->x[0] = m->initial[0];
    m->x[1] = m->initial[1];
    m->x[2] = m->initial[2];
    m->n_min = 1.0;
    plant_outputs(m);
}}

static void sg_model_start(sg_model *m)
{{
    m->x[0] = m->initial[0];
    m->x[1] = m->initial[1];
    m->x[2] = m->initial[2];
    m->n_min = plant_minimum_substeps(m);
    plant_outputs(m);
}}

/* one sample of Ts: models.plant.plant_step_rk4 with the force held (zero-order hold) */
static int sg_model_sample(sg_model *m)
{{
    double u = m->command;
    double force, h, n, steps;
    double x1 = m->x[0], x2 = m->x[1], z = m->x[2];
    long j, count;
    u = u < -m->axis.u_max ? -m->axis.u_max : u;
    u = u > m->axis.u_max ? m->axis.u_max : u;
    force = ({slope}) * u;
    n = m->n_min;
    if (m->friction.kind == PLANT_FRICTION_DYNAMIC && m->max_rate_step > 0.0) {{
        steps = m->friction.sigma0 * fabs(m->x[1]) / {g} * SG_TS / m->max_rate_step;
        if (!(steps <= SG_MAX_SUBSTEPS)) {{
            steps = SG_MAX_SUBSTEPS;
        }}
        steps = ceil(steps);
        n = steps > n ? steps : n;
    }}
    count = (long)n;
    h = SG_TS / (double)count;
    for (j = 0; j < count; ++j) {{
        double a1, a2, a3, b1, b2, b3, c1, c2, c3, d1, d2, d3;
        plant_slopes(m, x1, x2, z, force, &a1, &a2, &a3);
        plant_slopes(m, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2, z + 0.5 * h * a3, force,
                     &b1, &b2, &b3);
        plant_slopes(m, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2, z + 0.5 * h * b3, force,
                     &c1, &c2, &c3);
        plant_slopes(m, x1 + h * c1, x2 + h * c2, z + h * c3, force, &d1, &d2, &d3);
        x1 = x1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1);
        x2 = x2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2);
        z = z + h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3);
    }}
    m->x[0] = x1;
    m->x[1] = x2;
    m->x[2] = z;
    plant_outputs(m);
    return isfinite(x1) && isfinite(x2) && isfinite(z) ? 0 : 1;
}}
"""


def plant_model(
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    *,
    Ts: float = 1e-4,
    integrator: Integrator | None = None,
    initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
    identifier: str = "servogantry_plant",
) -> FmuModel:
    """The :class:`FmuModel` of one axis with friction, integrated as the simulator does.

    Parameters
    ----------
    axis : Axis, optional
        Default ``Axis()``.
    friction : FrictionModel, optional
        Default ``LuGre()``.
    Ts : float
        Sample period [s] (the communication step); > 0.
    integrator : Integrator, optional
        Default RK4 x 10; ``method`` must be ``"rk4"``; ``substeps``, ``max_rate_step``
        become parameters.
    initial_state : (x1, x2, z)
        Start values of the ``initial.*`` parameters [m, m/s, m].
    identifier : str
        ``modelIdentifier``.

    Returns
    -------
    FmuModel
    """
    from servogantry.models.base import ParameterError

    axis = axis or Axis()
    friction = friction or friction_module.LuGre()
    integrator = integrator or Integrator(method="rk4")
    if integrator.method != "rk4":
        raise ParameterError(
            f"integrator.method = {integrator.method!r}: the plant FMU integrates with 'rk4'"
        )
    if not Ts > 0:
        raise ParameterError(f"Ts = {Ts!r}: must be > 0 [s]")
    packed = friction.to_array()
    variables = [
        Variable("command", "input", "continuous", "V",
                 "command u [V], clipped at axis.u_max, held over the sample", 0.0, "m->command"),
        Variable("disturbance", "input", "continuous", "N",
                 "external force d [N] added to eq. (2), held over the sample", 0.0,
                 "m->disturbance"),
        Variable("position", "output", "continuous", "m", "position x1 [m], eq. (1)", None,
                 "m->x[0]"),
        Variable("velocity", "output", "continuous", "m/s", "velocity x2 [m/s], eq. (1)", None,
                 "m->x[1]"),
        Variable("z", "output", "continuous", "m", "bristle deflection z [m], eq. (4)", None,
                 "m->x[2]"),
        Variable("friction_force", "output", "continuous", "N",
                 "friction force F_f [N], eq. (5)", None, "m->friction_force"),
    ]  # fmt: skip
    for name in AXIS_FIELDS:
        doc = Axis.model_fields[name].description
        variables.append(Variable(f"axis.{name}", "parameter", "fixed", unit_of(doc), doc,
                                  float(getattr(axis, name)), f"m->axis.{name}"))  # fmt: skip
    for (name, doc), value in zip(FRICTION_FIELDS, packed, strict=True):
        variables.append(Variable(f"friction.{name}", "parameter", "fixed", unit_of(doc), doc,
                                  float(value), f"m->friction.{name}"))  # fmt: skip
    variables += [
        Variable("integrator.substeps", "parameter", "fixed", "1",
                 "RK4 sub-steps per sample, minimum (whole number) [1]",
                 float(integrator.substeps), "m->substeps"),
        Variable("integrator.max_rate_step", "parameter", "fixed", "1",
                 "more sub-steps when the LuGre rate sigma0 |x2| / g(x2) times the sub-step "
                 "exceeds this; 0 disables [1]", float(integrator.max_rate_step),
                 "m->max_rate_step"),
    ]  # fmt: skip
    for i, (name, doc) in enumerate(INITIAL_FIELDS):
        variables.append(Variable(f"initial.{name}", "parameter", "fixed", unit_of(doc), doc,
                                  float(initial_state[i]), f"m->initial[{i}]"))  # fmt: skip
    variables.append(
        Variable(
            "Ts", "local", "constant", "s", "sample period [s]: the communication step", Ts, "m->Ts"
        )
    )
    kind = "dynamic" if packed[0] == DYNAMIC else "static"
    return FmuModel(
        identifier=identifier,
        model_name="servogantry axis with friction",
        description=(
            f"one axis with {type(friction).__name__} friction ({kind}), RK4 as the "
            "simulator: command and disturbance at t_k held over [t_k, t_k + Ts)"
        ),
        Ts=Ts,
        variables=variables,
        c_model=_c_model([v for v in variables if v.causality == "parameter"]),
        record={
            "axis": axis.model_dump(mode="json"),
            "friction": friction.model_dump(mode="json"),
            "friction_model": type(friction).__name__,
            "integrator": integrator.model_dump(mode="json"),
            "initial_state": list(initial_state),
            "Ts": Ts,
        },
    )
