"""The plant of one axis in C: eqs. (1)-(6), shared by the plant FMU and the C virtual stage.

The friction rate and force (``friction_state_rate``, ``friction_force``,
``stribeck_g`` of :mod:`servogantry.models.friction_kernels`) are translated from
the simulator's numba source; the right-hand side and the RK4 step are
written here in C (the translator refuses loops): the simulator's classic
RK4 (:func:`~servogantry.models.plant.plant_step_rk4`, zero-order hold)
with its sub-step rule (:func:`~servogantry.models.plant.substep_count`;
the minimum of :func:`~servogantry.simulation.engine.integrator.
minimum_substeps` as ``plant_minimum_substeps``), operation for operation.

Two flavours of the external force ``d`` [N] of eq. (2):

- ``disturbance="input"`` (the FMU): ``d`` is an argument of the step, held
  over it;
- ``disturbance="model"`` (the virtual stage): ``d(t, x1)`` of the packed
  :meth:`~servogantry.models.parameters.Disturbance.to_array` layout
  (sines, steps, position ripple) as
  :func:`~servogantry.models.plant.disturbance_force`, evaluated at the RK4
  stage times; the step then takes its start time ``t0`` [s].

Defines ``plant_axis_params``, ``plant_friction_params``, ``plant_params``
(``axis``, ``friction``, ``substeps``, ``max_rate_step`` and, for the model
flavour, ``dp``: the packed disturbance), ``plant_slopes``,
``plant_minimum_substeps(p, Ts)``, ``plant_rk4_step`` (returns the
right-hand-side evaluations) and ``plant_friction_output(p, x2, z)`` (the
friction force [N]). Needs ``<math.h>``.
"""

from __future__ import annotations

import math

from servogantry.codegen.translate import REAL, Scalar, Struct, Translator
from servogantry.models import friction_kernels as friction_module
from servogantry.models.plant import MAX_SUBSTEPS, TWO_PI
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
    ("sigma2", "viscous friction for v >= 0 [N s/m], eq. (5)"),
    ("F0", "constant force offset, added always [N], eq. (5)"),
    ("Fc_neg", "Coulomb level for v < 0 [N], eq. (6)"),
    ("Fs_neg", "stiction level for v < 0 [N], eq. (6)"),
    ("sigma2_neg", "viscous friction for v < 0 [N s/m], eq. (5)"),
)
assert tuple(n for n, _ in FRICTION_FIELDS) == friction_module.LAYOUT
#: Fields of ``plant_axis_params`` (:class:`~servogantry.models.parameters.Axis`).
AXIS_FIELDS = ("M", "C", "K", "K_F", "K_u", "u_max")
#: The two flavours of the external force.
DISTURBANCES = ("input", "model")


def _translate_friction() -> tuple[str, str, str]:
    """C of the friction functions; the calls of rate and force (on ``p->friction``)."""
    t = Translator("plant")
    fp = Struct("plant_friction_params", tuple(n for n, _ in FRICTION_FIELDS))
    real = Scalar(REAL)
    rate = t.function(friction_module.friction_state_rate, {"v": real, "z": real, "fp": fp})
    force = t.function(friction_module.friction_force,
                       {"v": real, "z": real, "zdot": real, "fp": fp})  # fmt: skip
    t.function(friction_module.stribeck_g, {"v": real, "fp": fp})
    text = "\n".join([
        *(f"#define {k} {v}" for k, v in t.defines.items()),
        *t.helper_definitions(),
        *(f.code for f in t.functions.values()),
    ])  # fmt: skip
    fpc = "&p->friction"
    return (
        text,
        rate.call({"v": "x2", "z": "z", "fp": fpc}),
        force.call({"v": "x2", "z": "z", "zdot": "zdot", "fp": fpc}),
    )


_DISTURBANCE_C = f"""/* d(t, y) [N] of eq. (1): models.plant.disturbance_force, packed layout */
#define PLANT_TWO_PI {TWO_PI!r}

static double plant_disturbance(const double *dp, double t, double y)
{{
    double d = 0.0;
    long n = (long)dp[0], m, i, j, r;
    for (i = 0; i < n; ++i) {{
        double a = dp[1 + 3 * i];
        double f = dp[2 + 3 * i];
        double ph = dp[3 + 3 * i];
        d += a * sin(PLANT_TWO_PI * f * t + ph);
    }}
    j = 1 + 3 * n;
    m = (long)dp[j];
    for (i = 0; i < m; ++i) {{
        if (t >= dp[j + 1 + 2 * i]) {{
            d += dp[j + 2 + 2 * i];
        }}
    }}
    r = j + 1 + 2 * m;
    if (dp[r] != 0.0) {{
        d += dp[r] * sin(PLANT_TWO_PI * y / dp[r + 1] + dp[r + 2]);
    }}
    return d;
}}
"""


def plant_c(disturbance: str = "input") -> str:
    """C99 of the plant (types, translated friction, right-hand side, RK4 step).

    Parameters
    ----------
    disturbance : str
        ``"input"``: ``plant_rk4_step(p, n_min, Ts, x, force, d)`` with ``d``
        [N] held; ``"model"``: ``plant_rk4_step(p, n_min, t0, Ts, x, force)``
        with ``d(t, x1)`` from ``p->dp`` (see the module docstring).

    Returns
    -------
    str
    """
    if disturbance not in DISTURBANCES:
        raise ValueError(f"disturbance = {disturbance!r}: one of {', '.join(DISTURBANCES)}")
    model = disturbance == "model"
    friction_c, rate, force = _translate_friction()
    axis_fields = "".join(f"    double {n};\n" for n in AXIS_FIELDS)
    friction_fields = "".join(f"    double {n};\n" for n, _ in FRICTION_FIELDS)
    dp_field = "    const double *dp;     /* packed disturbance, Disturbance.to_array() */\n"
    # the right-hand side's extra argument, and its value at the RK4 stages a..d
    if model:
        arg, d_expr = "double t", "plant_disturbance(p->dp, t, x1)"
        stages = ("t", "t + 0.5 * h", "t + 0.5 * h", "t + h")
        forces = ("fa", "fm", "fm", "fb")
        signature = "double t0, double Ts, double x[3], double force0"
        head = (
            "    double slope = (force0 - force0) / Ts; /* zero-order hold, as plant_step_rk4 */\n"
        )
        loop_head = (
            "        double tj = (double)j * h;\n"
            "        double t = t0 + tj;\n"
            "        double fa = force0 + slope * tj;\n"
            "        double fm = force0 + slope * (tj + 0.5 * h);\n"
            "        double fb = force0 + slope * (tj + h);\n"
        )
    else:
        arg, d_expr = "double d", "d"
        stages = ("d", "d", "d", "d")
        forces = ("force", "force", "force", "force")
        signature = "double Ts, double x[3], double force, double d"
        head = loop_head = ""
    sa, sb, sc, sd = stages
    fa, fb, fc, fd = forces
    return f"""/* the plant (servogantry {package_version()}): eqs. (1)-(2), friction (4)-(6) */
typedef struct {{
{axis_fields}}} plant_axis_params;

typedef struct {{
{friction_fields}}} plant_friction_params;

#define SG_MAX_SUBSTEPS {MAX_SUBSTEPS}.0

typedef struct {{
    plant_axis_params axis;
    plant_friction_params friction;
    double substeps;      /* RK4 sub-steps per step (minimum) [1] */
    double max_rate_step; /* bound on the LuGre rate times the sub-step [1] */
{dp_field if model else ""}}} plant_params;

/* translated from servogantry.models.friction_kernels */
{friction_c}
{_DISTURBANCE_C if model else ""}
/* eqs. (2), (4): (x1', x2', z') as servogantry.models.plant.plant_slopes */
static void plant_slopes(const plant_params *p, {arg}, double x1, double x2, double z,
                         double force, double *d1, double *d2, double *d3)
{{
    double zdot = {rate};
    double ff = {force};
    *d1 = x2;
    *d2 = (force - p->axis.C * x2 - p->axis.K * x1 - ff + {d_expr}) / p->axis.M;
    *d3 = zdot;
}}

/* the friction force F_f [N] at velocity x2 [m/s], deflection z [m], eq. (5) */
static double plant_friction_output(const plant_params *p, double x2, double z)
{{
    double zdot = {rate};
    return {force};
}}

/* simulation.engine.integrator.minimum_substeps for steps of Ts [s]: the sticking
 * bristle mode (clamped at SG_MAX_SUBSTEPS, which the simulator refuses up front) */
static double plant_minimum_substeps(const plant_params *p, double Ts)
{{
    double rate, steps, sigma2;
    if (p->friction.kind != PLANT_FRICTION_KERNELS_DYNAMIC || p->max_rate_step == 0.0) {{
        return p->substeps;
    }}
    rate = sqrt(p->friction.beta0 / p->axis.M);
    sigma2 = p->friction.sigma2 > p->friction.sigma2_neg ? p->friction.sigma2
                                                         : p->friction.sigma2_neg;
    steps = (p->friction.beta1 + sigma2 + p->axis.C) / p->axis.M;
    rate = steps > rate ? steps : rate;
    steps = rate * Ts / p->max_rate_step;
    if (!(steps <= SG_MAX_SUBSTEPS)) {{
        steps = SG_MAX_SUBSTEPS;
    }}
    steps = ceil(steps);
    return steps > p->substeps ? steps : p->substeps;
}}

/* one step of Ts [s]: models.plant.plant_step_rk4 with the force [N] held (zero-order
 * hold); at least n_min sub-steps, more at speed (models.plant.substep_count); x in
 * place; returns the right-hand-side evaluations */
static long plant_rk4_step(const plant_params *p, double n_min, {signature})
{{
    double h, n, steps;
    double x1 = x[0], x2 = x[1], z = x[2];
    long j, count;
{head}    n = n_min;
    if (p->friction.kind == PLANT_FRICTION_KERNELS_DYNAMIC && p->max_rate_step > 0.0) {{
        steps = p->friction.sigma0 * fabs(x[1]) / plant_stribeck_g(x[1], &p->friction) * Ts
                / p->max_rate_step;
        if (!(steps <= SG_MAX_SUBSTEPS)) {{
            steps = SG_MAX_SUBSTEPS;
        }}
        steps = ceil(steps);
        n = steps > n ? steps : n;
    }}
    count = (long)n;
    h = Ts / (double)count;
    for (j = 0; j < count; ++j) {{
        double a1, a2, a3, b1, b2, b3, c1, c2, c3, d1, d2, d3;
{loop_head}        plant_slopes(p, {sa}, x1, x2, z, {fa}, &a1, &a2, &a3);
        plant_slopes(p, {sb}, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2, z + 0.5 * h * a3, {fb},
                     &b1, &b2, &b3);
        plant_slopes(p, {sc}, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2, z + 0.5 * h * b3, {fc},
                     &c1, &c2, &c3);
        plant_slopes(p, {sd}, x1 + h * c1, x2 + h * c2, z + h * c3, {fd}, &d1, &d2, &d3);
        x1 = x1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1);
        x2 = x2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2);
        z = z + h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3);
    }}
    x[0] = x1;
    x[1] = x2;
    x[2] = z;
    return 4 * count;
}}
"""


def c_double(value: float) -> str:
    """A C literal of the float64 ``value`` that parses back to it exactly (17 digits).

    Parameters
    ----------
    value : float
        Finite.
    """
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{value!r}: a C parameter must be finite")
    text = repr(value)
    return text if any(c in text for c in ".en") else text + ".0"
