"""The text of the C99 pair around the translated kernels.

:class:`_Emitter` translates the velocity estimator and the step kernel of a
controller (:mod:`servogantry.codegen.translate`), then lays out
``<name>.h`` (the parameter, state and signal structs, their initialiser,
the declarations of ``<name>_init``, ``<name>_reset`` and ``<name>_step``)
and ``<name>.c`` (their definitions). Every struct field is documented by
:func:`describe`: description, unit and equation. A command filter chain
adds the text of :mod:`servogantry.codegen.filter_c` (coefficients, memory,
the window before the law and the shaping after it).
"""

from __future__ import annotations

import inspect
import json
from types import ModuleType

from servogantry.codegen.filter_c import FilterChainC
from servogantry.codegen.translate import (
    REAL,
    CFunction,
    Constant,
    Scalar,
    Struct,
    TranslationError,
    Translator,
    Vector,
)
from servogantry.controllers import velocity
from servogantry.controllers.base import Controller
from servogantry.simulation.results import package_version

#: Names of the reference entries ``ref = [yd, yd', yd'']`` in C.
REFERENCE_NAMES = ("yd", "yd_dot", "yd_ddot")


def describe(name: str, module: ModuleType, controller: Controller) -> str:
    """Documentation of a packed entry: ``description [unit], equation``.

    The controller's own pydantic field description is used when it has a
    field of that name with a unit; otherwise the ``FIELD_DOCS`` table next
    to the kernel's layout.

    Parameters
    ----------
    name : str
        Layout name.
    module : module
        The kernel module (its ``FIELD_DOCS``).
    controller : Controller
        The controller whose field descriptions take precedence.

    Returns
    -------
    str
    """
    field = type(controller).model_fields.get(name)
    if field is not None and field.description and "[" in field.description:
        return field.description
    try:
        return module.FIELD_DOCS[name]
    except KeyError:
        raise TranslationError(
            f"{module.__name__}.FIELD_DOCS has no entry for {name!r} (unit and equation)"
        ) from None


def _comment(text: str) -> str:
    return text.replace("*/", "* /").replace("/*", "/ *")


class _Emitter:
    """Lay out the structs and the public functions around the translated kernels."""

    def __init__(self, prefix, float32, controller, module, kernel, compiled, filters=None):
        self.p = prefix
        self.t = Translator(prefix, float32=float32)
        self.real = self.t.real
        # filters: (packed chain, the filters) with at least one section, or None
        self.chain = None
        if filters is not None:
            w = compiled.window_index
            window = (module.STATE_LAYOUT[w], module.STATE_LAYOUT[w + 1])
            self.chain = FilterChainC(prefix, self.t, filters[0], filters[1], window)
        self.controller = controller
        self.module = module
        self.kernel = kernel
        self.compiled = compiled
        self.signals = tuple(module.SIGNALS)
        self.types = {
            "law_params": f"{prefix}_law_params",
            "velocity_params": f"{prefix}_velocity_params",
            "params": f"{prefix}_params",
            "law_state": f"{prefix}_law_state",
            "velocity_state": f"{prefix}_velocity_state",
            "signals": f"{prefix}_signals",
            "state": f"{prefix}_state",
        }
        self.param_fields = (
            *(f"law.{n}" for n in module.LAYOUT),
            *(f"velocity.{n}" for n in velocity.PARAM_LAYOUT),
            *(f"initial.{n}" for n in module.STATE_LAYOUT),
            "u_max",
        )

    # --- translation ---

    def _translate(self) -> tuple[CFunction, CFunction, dict[str, str]]:
        ty = self.types
        vel = self.t.function(
            velocity.estimate_velocity,
            {
                "vp": Struct(ty["velocity_params"], velocity.PARAM_LAYOUT),
                "vs": Struct(ty["velocity_state"], velocity.STATE_LAYOUT),
                "y": Scalar(REAL),
                "v_true": Constant("NAN"),
            },
        )
        names = list(inspect.signature(getattr(self.kernel, "py_func", self.kernel)).parameters)
        if len(names) != 7:
            raise TranslationError(
                f"{self.module.__name__}: a step kernel takes (p, state, y, v, t, ref, sig)"
            )
        p, st, y, v, t, ref, sig = names
        bindings = {
            p: Struct(ty["law_params"], self.module.LAYOUT),
            st: Struct(ty["law_state"], self.module.STATE_LAYOUT),
            y: Scalar(REAL),
            v: Scalar(REAL),
            t: Scalar(REAL),
            ref: Vector(REFERENCE_NAMES),
            sig: Struct(ty["signals"], self.signals),
        }
        law = self.t.function(self.kernel, bindings)
        if t in law.used:
            raise TranslationError(
                f"{law.py_name} uses the time {t!r}: a deployed controller runs on samples; "
                "derive what it needs from the state instead"
            )
        if p in law.written:
            raise TranslationError(f"{law.py_name} writes its parameters {p!r}")
        args = {
            p: "&params->law", st: "&state->law", y: "y_meas", v: "v",
            sig: "&state->signals", **{n: n for n in REFERENCE_NAMES},
        }  # fmt: skip
        return vel, law, args

    # --- text ---

    def _struct(self, typename: str, fields, docs, what: str) -> str:
        lines = [f"/** {what} */\ntypedef struct {{\n"]
        width = max(len(f) for f in fields) + 1
        for field, doc in zip(fields, docs, strict=True):
            lines.append(f"    {field + ';':<{width}} /**< {_comment(doc)} */\n")
        lines.append(f"}} {typename};\n")
        return "".join(lines)

    def _fields(self, names, module) -> tuple[list[str], list[str]]:
        decls = [f"{self.real} {n}" for n in names]
        docs = [describe(n, module, self.controller) for n in names]
        return decls, docs

    def _init_list(self, names, values) -> str:
        pairs = zip(names, values, strict=True)
        items = [f"        .{n} = {self.t.literal(float(x))}" for n, x in pairs]
        return ", \\\n".join(items)

    def emit(self, record: dict) -> tuple[str, str]:
        vel, law, law_args = self._translate()
        p, ty, r, m = self.p, self.types, self.real, self.module
        guard = f"SERVOGANTRY_{p.upper()}_H"
        c = self.compiled
        structs = []
        decls, docs = self._fields(m.LAYOUT, m)
        structs.append(self._struct(ty["law_params"], decls, docs,
                                    f"Parameters of the control law ({m.__name__})."))  # fmt: skip
        decls, docs = self._fields(velocity.PARAM_LAYOUT, velocity)
        structs.append(self._struct(ty["velocity_params"], decls, docs,
                                    "Parameters of the velocity estimator "
                                    "(servogantry.controllers.velocity)."))  # fmt: skip
        decls, docs = self._fields(m.STATE_LAYOUT, m)
        structs.append(self._struct(ty["law_state"], decls, docs, "State of the control law."))
        decls, docs = self._fields(velocity.STATE_LAYOUT, velocity)
        structs.append(self._struct(ty["velocity_state"], decls, docs,
                                    "State of the velocity estimator."))  # fmt: skip
        if self.signals:
            decls, docs = self._fields(self.signals, m)
            structs.append(self._struct(ty["signals"], decls, docs,
                                        "Internal signals of the last step (the simulator's "
                                        "logged signals of the same names)."))  # fmt: skip
        param_fields = [
            f"{ty['law_params']} law",
            f"{ty['velocity_params']} velocity",
            f"{ty['law_state']} initial",
            f"{r} u_max",
        ]
        param_docs = ["control law", "velocity estimator",
                      "initial law state, copied into the state by init and restored by reset",
                      "output clip |u| <= u_max after the law, as the simulator's amplifier "
                      "[V], s. 8"]  # fmt: skip
        state_fields = [f"{ty['law_state']} law", f"{ty['velocity_state']} velocity"]
        state_docs = ["control law state", "velocity estimator state"]
        if self.chain is not None:
            structs.append(self.chain.typedefs())
            for fields, docs, (decl, doc) in (
                (param_fields, param_docs, self.chain.params_field()),
                (state_fields, state_docs, self.chain.state_field()),
            ):
                fields.append(decl)
                docs.append(doc)
        structs.append(
            self._struct(
                ty["params"],
                param_fields,
                param_docs,
                "Everything a step reads; may be changed between steps.",
            )
        )
        if self.signals:
            state_fields.append(f"{ty['signals']} signals")
            state_docs.append("internal signals of the last step")
        state_fields += [f"{ty['law_state']} initial", f"{r} v", f"{r} u", "unsigned long k"]
        state_docs += ["law state restored by reset (from params->initial at init)",
                       "velocity estimate of the last step [m/s], s. 8",
                       "command of the last step [V]",
                       "steps since init or reset (sample counter) [-]"]  # fmt: skip
        what = "Everything a step updates (no state to carry by hand)."
        structs.append(self._struct(ty["state"], state_fields, state_docs, what))

        groups = (
            ("law", m.LAYOUT, c.params),
            ("velocity", velocity.PARAM_LAYOUT, c.velocity_params),
            ("initial", m.STATE_LAYOUT, c.initial_state),
        )
        init = (
            "{ \\\n"
            + "".join(
                f"    .{g} = {{ \\\n{self._init_list(names, values)} \\\n    }}, \\\n"
                for g, names, values in groups
            )
            + (self.chain.initialiser() if self.chain is not None else "")
            + f"    .u_max = {self.t.literal(self.controller_u_max())} \\\n}}"
        )
        step_sig = (
            f"{r} {p}_step({ty['state']} *state, const {ty['params']} *params, "
            f"{r} y_meas, {r} yd, {r} yd_dot, {r} yd_ddot)"
        )
        intro = self._intro(record, vel, law)
        what = (
            "velocity estimate from y_meas [m], control law with the\n * reference yd [m], "
            "yd_dot [m/s], yd_ddot [m/s^2], clip at params->u_max."
            if self.chain is None
            else "velocity estimate from y_meas [m], the law's clip window\n * "
            "[u_low, u_high] from the command filter chain, control law with the reference\n"
            " * yd [m], yd_dot [m/s], yd_ddot [m/s^2], window limit, filter chain, clip at\n"
            " * params->u_max."
        )
        memory = "" if self.chain is None else "filter memory, "
        header = f"""{intro}
#ifndef {guard}
#define {guard}

#ifdef __cplusplus
extern "C" {{
#endif

{chr(10).join(structs)}
/** Parameters compiled for the recorded context (C99 designated initialiser). */
#define {p.upper()}_PARAMS_INIT {init}

/** The parameters of {p.upper()}_PARAMS_INIT. */
extern const {ty["params"]} {p}_default_params;

/** Set the initial law state from params->initial, then reset. */
void {p}_init({ty["state"]} *state, const {ty["params"]} *params);

/** Back to the initial state (law state, estimator, {memory}signals, counter). */
void {p}_reset({ty["state"]} *state);

/**
 * One control sample: {what}
 * Updates *state in place; returns the command u [V] (not finite only if the
 * controller diverged: the simulator stops the run there).
 */
{step_sig};

#ifdef __cplusplus
}}
#endif

#endif /* {guard} */
"""
        source = self._source(vel, law, law_args, step_sig)
        return header, source

    def controller_u_max(self) -> float:
        return float(self.compiled.params[self.module.LAYOUT.index("u_max")])

    def _intro(self, record: dict, vel: CFunction, law: CFunction) -> str:
        p = self.p
        doc = (type(self.controller).__doc__ or self.module.__doc__ or "").strip()
        doc = doc.splitlines()[0] if doc else ""
        lines = [
            f"{p}.h: {self.controller.name} controller in C99, generated by servogantry "
            f"{record['servogantry']}",
            "(`servogantry codegen`). Do not edit: regenerate from the parameter set below.",
            "",
            f"{doc}",
            f"Kernels translated from their Python source: {law.py_name},",
            f"{vel.py_name}; equations of docs/theory.md as cited per field.",
            "",
            "Use (no dynamic allocation, no I/O, only math.h):",
            f"    {p}_params params = {p}_default_params;  (or = {p.upper()}_PARAMS_INIT)",
            f"    {p}_state state;",
            f"    {p}_init(&state, &params);",
            f"    every Ts = params.velocity.Ts: u = {p}_step(&state, &params, y, yd, yd_dot, "
            "yd_ddot);",
            "",
            f"Precision: {self.real} throughout. The generated arithmetic is the numba kernel's,",
            "operation for operation: compiled in ISO C mode (-std=c99, which turns",
            "floating-point contraction off) without -ffast-math, float64 commands equal the",
            "simulator's bit for bit on the same libm.",
            "Time: the kernels take t but use none; state->k counts the steps.",
            "",
            "Generated from (JSON):",
            *json.dumps(record, indent=2).splitlines(),
        ]
        body = "".join(f" * {_comment(line)}".rstrip() + "\n" for line in lines)
        return f"/*\n{body} */"

    def _source(self, vel: CFunction, law: CFunction, law_args: dict, step_sig: str) -> str:
        p, ty, r, m = self.p, self.types, self.real, self.module
        parts = [
            f"/* {p}.c: generated by servogantry {package_version()} (`servogantry codegen`); "
            "do not edit. See {p}.h. */\n".replace("{p}", p),
            f'#include "{p}.h"\n\n#include <math.h>\n',
        ]
        if self.t.defines:
            parts.append("".join(f"#define {k} {v}\n" for k, v in self.t.defines.items()))
        self.t.helpers |= {"min", "max"}  # the output clip
        parts += self.t.helper_definitions()
        parts += [f.code for f in self.t.functions.values()]
        if self.chain is not None:
            parts.append(self.chain.functions())
        parts.append(f"const {ty['params']} {p}_default_params = {p.upper()}_PARAMS_INIT;\n")
        zero = self.t.literal(0.0)
        reset = [f"    state->law.{n} = state->initial.{n};\n" for n in m.STATE_LAYOUT]
        reset += [f"    state->velocity.{n} = {zero};\n" for n in velocity.STATE_LAYOUT]
        reset += [f"    state->signals.{n} = {zero};\n" for n in self.signals]
        if self.chain is not None:
            reset = ["    int i;\n", *reset, *self.chain.reset_lines()]
        reset += [f"    state->v = {zero};\n", f"    state->u = {zero};\n", "    state->k = 0UL;\n"]
        parts.append(f"void {p}_reset({ty['state']} *state)\n{{\n{''.join(reset)}}}\n")
        init = "".join(f"    state->initial.{n} = params->initial.{n};\n" for n in m.STATE_LAYOUT)
        parts.append(
            f"void {p}_init({ty['state']} *state, const {ty['params']} *params)\n"
            f"{{\n{init}    {p}_reset(state);\n}}\n"
        )
        unused = "".join(f"    (void){n};\n" for n in REFERENCE_NAMES if n not in law.used)
        vel_call = vel.call({"vp": "&params->velocity", "vs": "&state->velocity", "y": "y_meas"})
        law_call = law.call(law_args)
        chain = self.chain
        clip = (
            "    /* the clip at u_max that the simulator applies (simulation.engine) */\n"
            f"    u = {p}_min({p}_max(u, -params->u_max), params->u_max);\n"
        )
        parts.append(
            f"{step_sig}\n{{\n"
            f"    {r} v;\n    {r} u;\n"
            + (f"    {r} u_low;\n    {r} u_high;\n" if chain is not None else "")
            + f"{unused}"
            f"    /* velocity from the measured position ({vel.py_name}) */\n"
            f"    v = {vel_call};\n"
            + (chain.before_law() if chain is not None else "")
            + f"    /* control law ({law.py_name}) */\n"
            f"    u = {law_call};\n"
            + (chain.after_law() if chain is not None else clip)
            + "    state->v = v;\n    state->u = u;\n    state->k += 1UL;\n"
            "    return u;\n}\n"
        )
        return "\n".join(parts)
