"""The FMU model of the plant: one axis, eqs. (1)-(6), with its friction model.

The plant C (types, friction translated from the simulator's numba source,
right-hand side and the RK4 step with the simulator's sub-step rule) is
:func:`servogantry.codegen.plant_c.plant_c`, shared with the C virtual
stage (:mod:`servogantry.codegen.stage`); this module wraps
it as the ``sg_model`` of the FMI glue: one sample of ``Ts`` per step.

Inputs ``command`` u [V] (clipped at ``axis.u_max`` as the amplifier) and
``disturbance`` d [N], held over each sample (zero-order hold); outputs the
true ``position``, ``velocity``, bristle deflection ``z`` and ``friction_force``.
The axis is the rigid body: non-rigid ``dynamics`` (a two-mass stage,
further modes, an actuator lag or delay) are refused (:func:`check_rigid`).
"""

from __future__ import annotations

from servogantry.codegen.fmu.model_description import FmuModel, Variable, unit_of
from servogantry.codegen.plant_c import AXIS_FIELDS, FRICTION_FIELDS, plant_c
from servogantry.models import friction as friction_module
from servogantry.models.base import ParameterError
from servogantry.models.dynamics import Dynamics
from servogantry.models.friction import DYNAMIC, FrictionModel
from servogantry.models.parameters import Axis
from servogantry.simulation.engine.integrator import Integrator

INITIAL_FIELDS = (
    ("x1", "initial position [m]"),
    ("x2", "initial velocity [m/s]"),
    ("z", "initial bristle deflection [m]"),
)


def _c_model(defaults: list[Variable]) -> str:
    return f"""{plant_c("input")}
typedef struct {{
    plant_params plant;
    double initial[3];    /* x1 [m], x2 [m/s], z [m] at the start */
    double command;       /* u [V], held over the sample */
    double disturbance;   /* d [N], held over the sample */
    double x[3];          /* x1 [m], x2 [m/s], z [m] */
    double friction_force; /* F_f at the current state [N] */
    double n_min;         /* sub-steps per sample from the bristle mode */
    double Ts;            /* sample period [s] */
}} sg_model;

static void plant_outputs(sg_model *m)
{{
    m->friction_force = plant_friction_output(&m->plant, m->x[1], m->x[2]);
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
    m->n_min = plant_minimum_substeps(&m->plant, SG_TS);
    plant_outputs(m);
}}

/* one sample of Ts: models.plant.plant_step_rk4 with the force held (zero-order hold) */
static int sg_model_sample(sg_model *m)
{{
    double u = m->command;
    double force;
    u = u < -m->plant.axis.u_max ? -m->plant.axis.u_max : u;
    u = u > m->plant.axis.u_max ? m->plant.axis.u_max : u;
    force = (m->plant.axis.K_F * m->plant.axis.K_u) * u;
    plant_rk4_step(&m->plant, m->n_min, SG_TS, m->x, force, m->disturbance);
    plant_outputs(m);
    return isfinite(m->x[0]) && isfinite(m->x[1]) && isfinite(m->x[2]) ? 0 : 1;
}}
"""


def check_rigid(dynamics: Dynamics | dict | None, where: str = "the plant FMU") -> None:
    """Refuse non-rigid ``dynamics`` (:mod:`servogantry.models.dynamics`), naming what is set.

    Parameters
    ----------
    dynamics : Dynamics, mapping or None
        The stage's dynamics beyond the rigid body; None: none.
    where : str
        What refuses, for the message.
    """
    if dynamics is None:
        return
    if isinstance(dynamics, dict):
        dynamics = Dynamics.from_dict(dynamics)
    if not isinstance(dynamics, Dynamics):
        raise ParameterError(f"dynamics = {dynamics!r}: must be a Dynamics or a mapping")
    dynamics.require_rigid(where)


def plant_model(
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
    *,
    Ts: float = 1e-4,
    integrator: Integrator | None = None,
    initial_state: tuple[float, float, float] = (0.0, 0.0, 0.0),
    identifier: str = "servogantry_plant",
    dynamics: Dynamics | dict | None = None,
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
    dynamics : Dynamics, mapping or None
        The stage's dynamics beyond the rigid body (a scenario's ``dynamics``):
        None or rigid only; anything else is refused (:func:`check_rigid`).

    Returns
    -------
    FmuModel
    """
    check_rigid(dynamics)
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
                                  float(getattr(axis, name)), f"m->plant.axis.{name}"))  # fmt: skip
    for (name, doc), value in zip(FRICTION_FIELDS, packed, strict=True):
        variables.append(Variable(f"friction.{name}", "parameter", "fixed", unit_of(doc), doc,
                                  float(value), f"m->plant.friction.{name}"))  # fmt: skip
    variables += [
        Variable("integrator.substeps", "parameter", "fixed", "1",
                 "RK4 sub-steps per sample, minimum (whole number) [1]",
                 float(integrator.substeps), "m->plant.substeps"),
        Variable("integrator.max_rate_step", "parameter", "fixed", "1",
                 "more sub-steps when the LuGre rate sigma0 |x2| / g(x2) times the sub-step "
                 "exceeds this; 0 disables [1]", float(integrator.max_rate_step),
                 "m->plant.max_rate_step"),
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
