"""C of the command filter chain around the law (:mod:`servogantry.controllers.filters`).

The chain's kernels loop over a packed array, outside the translatable subset
(:mod:`servogantry.codegen.translate`), so their C is written here from the
packed layout, statement for statement in the order of the Python kernels
(``filter_window``, ``filter_apply``, ``set_window``, ``shape_command``, with
the excitation offset 0 of a machine kept as ``+ 0.0``): compiled without
floating-point contraction, float64 commands equal the simulator's bit for
bit.

In the generated pair: the coefficients are ``params->filter[i].b0 ... a2``
(one :class:`FilterChainC` section struct per filter, in chain order), the
memory ``state->filter[i].w1, w2`` (zeroed by reset), and ``<name>_step``
runs the velocity estimate, the window into ``state->law.u_low/u_high``,
the law, then the window limit, the chain and the clip at ``params->u_max``.
As in the simulator, the window keeps the filtered command within the law's
own limit ``params->law.u_max`` (its nominal ``u_max``), the last clip is the
amplifier's ``params->u_max`` (the same value unless changed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from servogantry.codegen.translate import Translator
from servogantry.controllers.filters import SECTION, CommandFilter
from servogantry.models.base import ParameterError

#: Coefficients of one section (packed order) and their documentation.
COEFFICIENTS = ("b0", "b1", "b2", "a1", "a2")
_COEFFICIENT_DOCS = {
    "b0": "numerator coefficient of z^0 [-]",
    "b1": "numerator coefficient of z^-1 [-]",
    "b2": "numerator coefficient of z^-2 [-]",
    "a1": "denominator coefficient of z^-1 (a0 = 1) [-]",
    "a2": "denominator coefficient of z^-2 [-]",
}
_FLOAT32_MAX = float(np.finfo(np.float32).max)
_FLOAT32_TINY = float(np.finfo(np.float32).tiny)


def describe_filter(f: CommandFilter) -> str:
    """One line naming a filter and its parameters (units)."""
    if f.kind == "notch":
        return (f"notch {f.frequency_hz:g} Hz, width {f.width:g}, "
                f"depth {f.depth_db:g} dB")  # fmt: skip
    zeta = f", damping ratio {f.damping_ratio:g}" if f.order == 2 else ""
    return f"low-pass {f.frequency_hz:g} Hz, order {f.order}{zeta}"


def filter_record(f: CommandFilter) -> dict:
    """The ``{kind, ...}`` mapping of a filter (scenario-file form)."""
    return {"kind": f.kind, **f.model_dump(mode="json")}


def check_coefficients(packed: np.ndarray, float32: bool, field: str = "command_filters"):
    """Refuse non-finite coefficients and, in float32, values outside its range."""
    for i in range(int(packed[0])):
        for j, name in enumerate(COEFFICIENTS):
            value = float(packed[1 + SECTION * i + j])
            where = f"{field}[{i}]: coefficient {name} = {value!r}"
            if not math.isfinite(value):
                raise ParameterError(f"{where}: must be finite")
            if float32 and (abs(value) > _FLOAT32_MAX or 0.0 < abs(value) < _FLOAT32_TINY):
                raise ParameterError(
                    f"{where} is outside the float32 range "
                    f"[{_FLOAT32_TINY:.3g}, {_FLOAT32_MAX:.3g}]: generate in float64"
                )


class FilterChainC:
    """The C text of a packed command filter chain (module docstring).

    Parameters
    ----------
    prefix : str
        C prefix of the generated pair.
    translator : Translator
        The pair's translator (C type, literals, ``min``/``max`` helpers).
    packed : numpy.ndarray
        ``pack_filters(filters, Ts)[0]``: ``[n, (b0, b1, b2, a1, a2) per section]``.
    filters : sequence of Notch or LowPass
        The filters it was packed from (documentation).
    window : (str, str)
        Names of the law's state fields ``u_low``, ``u_high``.
    """

    def __init__(
        self,
        prefix: str,
        translator: Translator,
        packed: np.ndarray,
        filters: Sequence[CommandFilter],
        window: tuple[str, str],
    ) -> None:
        self.p = prefix
        self.t = translator
        self.r = translator.real
        self.n = int(packed[0])
        self.packed = packed
        self.filters = tuple(filters)
        self.window = window
        self.size = f"{prefix.upper()}_FILTER_SECTIONS"
        self.section = f"{prefix}_filter_section"
        self.memory = f"{prefix}_filter_memory"

    # --- header ---

    def typedefs(self) -> str:
        """``#define <NAME>_FILTER_SECTIONS`` and the section and memory structs."""
        r = self.r
        chain = "".join(f" *   [{i}] {describe_filter(f)}\n" for i, f in enumerate(self.filters))
        fields = "".join(
            f"    {r} {c + ';':<4} /**< {_COEFFICIENT_DOCS[c]} */\n" for c in COEFFICIENTS
        )
        return (
            "/**\n * Command filter chain (servogantry.controllers.filters), in order:\n"
            f"{chain}"
            " * Second-order sections, Tustin-discretised, prewarped at their frequency:\n"
            " * H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2).\n */\n"
            f"#define {self.size} {self.n}\n\n"
            "/** One section of the command filter chain (transposed direct form II). */\n"
            f"typedef struct {{\n{fields}}} {self.section};\n\n"
            "/** Memory of one section (transposed direct form II), zeroed by reset. */\n"
            f"typedef struct {{\n    {r} w1; /**< first delay element [V] */\n"
            f"    {r} w2; /**< second delay element [V] */\n}} {self.memory};\n"
        )

    def params_field(self) -> tuple[str, str]:
        """Declaration and documentation of the coefficients in ``<name>_params``."""
        return (
            f"{self.section} filter[{self.size}]",
            "command filter chain on the law's command, before the clip at u_max "
            "(sections in order; see above) [-], controllers.filters",
        )

    def state_field(self) -> tuple[str, str]:
        """Declaration and documentation of the memory in ``<name>_state``."""
        return f"{self.memory} filter[{self.size}]", "command filter chain memory [V]"

    def initialiser(self) -> str:
        """The ``.filter = {...}`` entry of the parameters' initialiser (macro lines)."""
        rows = []
        for i in range(self.n):
            values = self.packed[1 + SECTION * i : 1 + SECTION * (i + 1)]
            items = ", ".join(
                f".{c} = {self.t.literal(float(x))}"
                for c, x in zip(COEFFICIENTS, values, strict=True)
            )
            rows.append(f"        {{ {items} }}")
        return "    .filter = { \\\n" + ", \\\n".join(rows) + " \\\n    }, \\\n"

    # --- source ---

    def functions(self) -> str:
        """C definitions of the chain's kernels (after the ``min``/``max`` helpers)."""
        p, r, sec, mem, n = self.p, self.r, self.section, self.memory, self.size
        one, zero = self.t.literal(1.0), self.t.literal(0.0)
        return f"""/* servogantry.controllers.filters.filter_window (excitation offset 0)
 * The window (lo, hi) of commands c whose filtered command stays within +-u_max;
 * the chain's memory is not changed.
 */
static void {p}_filter_window(const {sec} *fp, const {mem} *fs, {r} u_max, {r} *lo, {r} *hi)
{{
    {r} g = {one};
    {r} h = {zero};
    int i;
    for (i = 0; i < {n}; ++i) {{
        {r} b0 = fp[i].b0;
        h = b0 * h + fs[i].w1;
        g = b0 * g;
    }}
    h = h + {zero}; /* the simulator's excitation offset: none on a machine */
    *lo = (-u_max - h) / g;
    *hi = (u_max - h) / g;
}}

/* servogantry.controllers.filters.filter_apply
 * One sample of the chain on input x; updates its memory, returns the output.
 */
static {r} {p}_filter_apply(const {sec} *fp, {mem} *fs, {r} x)
{{
    int i;
    for (i = 0; i < {n}; ++i) {{
        {r} y = fp[i].b0 * x + fs[i].w1;
        fs[i].w1 = fp[i].b1 * x - fp[i].a1 * y + fs[i].w2;
        fs[i].w2 = fp[i].b2 * x - fp[i].a2 * y;
        x = y;
    }}
    return x;
}}

/* servogantry.controllers.filters.shape_command (excitation offset 0)
 * The applied command from the law's command c: limited to the window [lo, hi],
 * filtered, clipped to +-u_max (catches the window's rounding).
 */
static {r} {p}_shape_command({r} c, {r} lo, {r} hi, const {sec} *fp, {mem} *fs, {r} u_max)
{{
    {r} u;
    c = {p}_min({p}_max(c, lo), hi);
    u = {p}_filter_apply(fp, fs, c) + {zero};
    return {p}_min({p}_max(u, -u_max), u_max);
}}
"""

    def reset_lines(self) -> list[str]:
        """Statements of ``<name>_reset`` zeroing the memory."""
        zero = self.t.literal(0.0)
        return [
            f"    for (i = 0; i < {self.size}; ++i) {{\n"
            f"        state->filter[i].w1 = {zero};\n"
            f"        state->filter[i].w2 = {zero};\n    }}\n"
        ]

    def before_law(self) -> str:
        """Step statements before the law: the window (``set_window``)."""
        lo, hi = self.window
        return (
            "    /* the law's clip window from the chain (controllers.filters.set_window) */\n"
            f"    {self.p}_filter_window(params->filter, state->filter, params->law.u_max, "
            "&u_low, &u_high);\n"
            f"    state->law.{lo} = u_low;\n    state->law.{hi} = u_high;\n"
        )

    def after_law(self) -> str:
        """Step statements after the law: window limit, chain, clip (``shape_command``)."""
        return (
            "    /* window limit, chain, clip at u_max (controllers.filters.shape_command) */\n"
            f"    u = {self.p}_shape_command(u, u_low, u_high, params->filter, state->filter, "
            "params->u_max);\n"
        )
