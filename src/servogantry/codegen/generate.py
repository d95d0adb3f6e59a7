"""C99 header/source pair of a controller, from the kernels the simulator runs.

One sample of the generated ``<name>_step`` does what one sample of the
simulator does between sensing and the plant (``simulation.engine``): the
velocity estimator of :mod:`servogantry.controllers.velocity`, the
controller's step kernel, then the clip ``|u| <= u_max``. Both kernels are
translated from their Python source by :mod:`servogantry.codegen.translate`;
their packed parameter and state arrays become named struct fields through
the layouts kept next to each kernel (``LAYOUT``, ``STATE_LAYOUT``,
``SIGNALS``, ``FIELD_DOCS``). With a command filter chain
(:mod:`servogantry.controllers.filters`) the step also sets the law's clip
window from the chain before the law and shapes its command after it
(:mod:`servogantry.codegen.filter_c`), as the simulator's loop does.

The text of the pair (structs, initialiser, public functions) is laid out by
:mod:`servogantry.codegen.emitter`; this module checks the controller and its
packed values, then records what the code was generated from.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

import numpy as np

from servogantry.codegen.emitter import REFERENCE_NAMES, _Emitter, describe
from servogantry.codegen.filter_c import check_coefficients, filter_record
from servogantry.codegen.translate import TranslationError
from servogantry.controllers import velocity
from servogantry.controllers.base import CompiledController, ControlContext, Controller
from servogantry.controllers.filters import CommandFilter, filter_from_dict, pack_filters
from servogantry.controllers.registry import CONTROLLERS, LAW_MODULES
from servogantry.models.base import ParameterError
from servogantry.models.friction import FRICTION_MODELS
from servogantry.simulation.results import package_version

__all__ = [
    "KERNEL_MODULES",
    "REFERENCE_NAMES",
    "GeneratedCode",
    "c_name",
    "describe",
    "generate",
    "resolve_controller",
]

#: Law module and step kernel of each built-in controller kind, from the
#: controllers' registry (the module holds the kernel's ``LAYOUT``,
#: ``STATE_LAYOUT``, ``SIGNALS`` and ``FIELD_DOCS``).
KERNEL_MODULES: dict[int, tuple[ModuleType, Callable]] = {
    cls.kind: (LAW_MODULES[cls.kind], cls.kernel) for cls in CONTROLLERS.values()
}
_FLOAT32_MAX = float(np.finfo(np.float32).max)
_FLOAT32_TINY = float(np.finfo(np.float32).tiny)
#: Largest magnitude of a packed parameter or initial state value: 81 orders above the
#: largest default (asmc's ``gamma3``, 1e19), and small enough that the step's products of
#: a few parameters and a signal stay far inside float64.
MAX_PARAMETER = 1e100
#: Operating points of the product check ``(y, v, yd, yd', yd'')`` [m, m/s, m, m/s, m/s^2]:
#: a 2 m error, 20 m/s and 1000 m/s^2, beyond any stage, both ways, and rest.
_PROBES = ((1.0, 10.0, -1.0, -10.0, -1e3), (-1.0, -10.0, 1.0, 10.0, 1e3), (0.0,) * 5)


@dataclass(frozen=True)
class GeneratedCode:
    """A generated C99 controller: header, source and what they were made from.

    Attributes
    ----------
    name : str
        C prefix and file stem (``<name>.h``, ``<name>.c``).
    header, source : str
        The contents of ``<name>.h`` and ``<name>.c``.
    compiled : CompiledController
        The packed parameters and initial state in the struct initialiser.
    signal_names : tuple of str
        Fields of the signals struct, in the order of ``compiled.signal_names``.
    param_fields : tuple of str
        Flat names of every parameter (``law.lam``, ``velocity.a``,
        ``initial.D_hat``, ``u_max``), the index order of the test harness's
        ``sg_set_param``.
    float32 : bool
        Single precision.
    record : dict
        The parameter set written into the header (JSON).
    command_filters : tuple of Notch or LowPass
        The command filter chain in the step (empty: none).
    filters : numpy.ndarray
        The chain packed by ``pack_filters`` (its coefficients are the
        initialiser's ``filter[i]``; ``[0.0]`` without filters).
    """

    name: str
    header: str
    source: str
    compiled: CompiledController
    signal_names: tuple[str, ...]
    param_fields: tuple[str, ...]
    float32: bool
    record: dict
    command_filters: tuple[CommandFilter, ...] = ()
    filters: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @property
    def param_values(self) -> tuple[float, ...]:
        """Values of ``param_fields`` in the generated initialiser."""
        c = self.compiled
        u_max = c.params[self.param_fields.index("law.u_max")]
        return (*map(float, c.params), *map(float, c.velocity_params),
                *map(float, c.initial_state), float(u_max))  # fmt: skip

    def param_value(self, field: str) -> float:
        """Value of one of ``param_fields`` in the generated initialiser.

        Parameters
        ----------
        field : str
            E.g. ``"law.lam"``, ``"velocity.a"``, ``"u_max"``.

        Returns
        -------
        float
        """
        return self.param_values[self.param_fields.index(field)]

    @property
    def real(self) -> str:
        """The C floating-point type (``double`` or ``float``)."""
        return "float" if self.float32 else "double"

    def write(self, out_dir: str | Path) -> tuple[Path, Path]:
        """Write ``<name>.h`` and ``<name>.c`` into ``out_dir`` (created if needed).

        Parameters
        ----------
        out_dir : str or Path
            Target folder.

        Returns
        -------
        (Path, Path)
            The header and source paths.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        h, c = out / f"{self.name}.h", out / f"{self.name}.c"
        h.write_text(self.header)
        c.write_text(self.source)
        return h, c


def resolve_controller(controller: Controller | str) -> Controller:
    """A controller instance from itself or its command-line name.

    Parameters
    ----------
    controller : Controller or str
        An instance, or a name of ``servogantry.controllers.CONTROLLERS``
        (default parameters).

    Returns
    -------
    Controller
    """
    if isinstance(controller, str):
        if controller not in CONTROLLERS:
            raise ParameterError(
                f"controller {controller!r}: must be one of {', '.join(sorted(CONTROLLERS))}"
            )
        return CONTROLLERS[controller]()
    if not isinstance(controller, Controller):
        raise ParameterError(f"codegen: a Controller or a name expected, got {controller!r}")
    return controller


def c_name(name: str) -> str:
    """The C prefix of a controller name (``pid-lugre`` -> ``pid_lugre``)."""
    out = re.sub(r"[^0-9A-Za-z_]", "_", name)
    if not out or out[0].isdigit():
        out = "c_" + out
    return out


def _friction_record(friction) -> dict:
    name = next(k for k, cls in FRICTION_MODELS.items() if type(friction) is cls)
    return {"model": name, **friction.model_dump(mode="json")}


def _check_values(compiled: CompiledController, module: ModuleType, float32: bool) -> None:
    """Refuse non-finite packed values, wrong layouts and float32 overflow."""
    groups = (
        ("law parameters", compiled.params, module.LAYOUT),
        ("velocity parameters", compiled.velocity_params, velocity.PARAM_LAYOUT),
        ("initial state", compiled.initial_state, module.STATE_LAYOUT),
    )
    for what, values, layout in groups:
        if values.shape != (len(layout),):
            raise TranslationError(
                f"{compiled.name}: {what} pack {values.shape[0]} values, the layout names "
                f"{len(layout)}"
            )
        for name, value in zip(layout, values, strict=True):
            if not math.isfinite(value):
                raise ParameterError(f"{compiled.name}: {name} = {float(value)!r}: must be finite")
            if float32 and (abs(value) > _FLOAT32_MAX or 0.0 < abs(value) < _FLOAT32_TINY):
                raise ParameterError(
                    f"{compiled.name}: {name} = {float(value)!r} is outside the float32 range "
                    f"[{_FLOAT32_TINY:.3g}, {_FLOAT32_MAX:.3g}]: generate in float64"
                )
    if tuple(compiled.signal_names) != tuple(module.SIGNALS):
        raise TranslationError(f"{compiled.name}: signals {compiled.signal_names} != SIGNALS")


def _given(controller: Controller) -> str:
    """The controller's own large numbers (``kp = 1e+308``), for messages."""
    big = [f"{k} = {v:.6g}" for k, v in controller.model_dump().items()
           if isinstance(v, float) and abs(v) > 1e6]  # fmt: skip
    return f" (the controller's {', '.join(big)})" if big else ""


def _check_products(controller: Controller, compiled: CompiledController, module: ModuleType,
                    kernel: Callable, float32: bool) -> None:  # fmt: skip
    """Refuse parameters of absurd size, or whose products in the step overflow.

    Every packed value must be at most :data:`MAX_PARAMETER` in magnitude, and one
    sample of the law (the kernel the C is translated from, the same float64
    arithmetic) at the operating points :data:`_PROBES`, its clip window open as
    in the runner, must give a finite command and state (within float32 with
    ``float32``).
    """
    groups = (
        ("law parameter", compiled.params, module.LAYOUT),
        ("velocity parameter", compiled.velocity_params, velocity.PARAM_LAYOUT),
        ("initial state", compiled.initial_state, module.STATE_LAYOUT),
    )
    for what, values, layout in groups:
        for name, value in zip(layout, values, strict=True):
            if abs(value) > MAX_PARAMETER:
                raise ParameterError(
                    f"{compiled.name}: {what} {name} = {value:.6g}: beyond the limit of "
                    f"+-{MAX_PARAMETER:g}{_given(controller)}; the generated C's products of it "
                    "with the stage's signals would overflow: check the gains and the nominal model"
                )
    limit = _FLOAT32_MAX if float32 else math.inf
    problem = _probe(kernel, compiled, compiled.params, module, limit)
    if problem is None:
        return
    culprits = []  # the law parameters that, set to 1 alone, make the sample finite
    for i, name in enumerate(module.LAYOUT):
        trial = compiled.params.copy()
        trial[i] = 1.0
        if compiled.params[i] != 1.0 and _probe(kernel, compiled, trial, module, limit) is None:
            culprits.append(f"{name} = {compiled.params[i]:.6g}")
    why = (f"because of {' or '.join(culprits)}" if culprits
           else "the parameters are out of proportion")  # fmt: skip
    raise ParameterError(
        f"{compiled.name}: {problem}{' (float32)' if float32 else ''}: {why}"
        f"{_given(controller)}; check the gains and the nominal model"
    )


def _probe(kernel: Callable, compiled: CompiledController, params: np.ndarray,
           module: ModuleType, limit: float) -> str | None:  # fmt: skip
    """What overflows in one sample of the law at :data:`_PROBES` with ``params`` (None:
    nothing; ``|x| < limit`` is finite, NaN fails it too)."""
    window = compiled.window_index
    open_window = (window, window + 1) if window >= 0 else ()
    for y, v, yd, yd_dot, yd_ddot in _PROBES:
        state = compiled.initial_state.copy()
        if window >= 0:
            state[window], state[window + 1] = -math.inf, math.inf
        signals = np.zeros(len(compiled.signal_names))
        ref = np.array([yd, yd_dot, yd_ddot])
        with np.errstate(all="ignore"):
            u = float(kernel(params, state, y, v, 0.0, ref, signals))
        bad = [n for i, (n, x) in enumerate(zip(module.STATE_LAYOUT, state, strict=True))
               if not abs(x) < limit and i not in open_window]  # fmt: skip
        if not abs(u) < limit or bad:
            what = f"the state {', '.join(bad)}" if bad else f"the command ({u!r})"
            return (f"{what} overflows in one sample at y - yd = {y - yd:g} m, v = {v:g} m/s, "
                    f"yd'' = {yd_ddot:g} m/s^2")  # fmt: skip
    return None


def generate(
    controller: Controller | str,
    ctx: ControlContext | None = None,
    *,
    float32: bool = False,
    name: str | None = None,
    source: dict | None = None,
    command_filters: Sequence[CommandFilter | dict] = (),
) -> GeneratedCode:
    """Generate the C99 pair of a controller for a control period and nominal model.

    Parameters
    ----------
    controller : Controller or str
        The controller (its parameters are validated at construction), or a
        name of ``CONTROLLERS`` for its defaults. Kernels: asmc (``asmc``,
        ``smc``, ``asmc-fixed``), ``pid``, ``pid-lugre``, ``pd``.
    ctx : ControlContext, optional
        Control period [s] and the controller's nominal model; default
        ``ControlContext(Ts=1e-4)`` (10 kHz, the default stage and LuGre).
    float32 : bool
        Single precision (``float``, ``expf``, ...) instead of ``double``.
    name : str, optional
        C prefix and file stem; default the controller name (``-`` -> ``_``).
    source : dict, optional
        Where the parameters came from (scenario, parameter file), recorded
        in the header next to the parameter set.
    command_filters : sequence of Notch, LowPass or mappings
        The command filter chain (``{kind: notch|low-pass, ...}`` as in a
        scenario's ``command_filters``), discretised for ``ctx.Ts``; the step
        then clips the law to the chain's window, filters its command and
        clips at ``u_max``, as the simulator. Default none (the step as without).

    Returns
    -------
    GeneratedCode
        Header and source text (nothing is written; see :meth:`GeneratedCode.write`).

    Raises
    ------
    ParameterError
        Invalid or non-deployable parameters (``"ideal"`` velocity, values
        outside the float32 range, a value beyond :data:`MAX_PARAMETER` or
        products in the step that overflow, a nominal model the controller
        refuses, a filter at or above the Nyquist frequency ``1 / (2 Ts)``).
    TranslationError
        A kernel outside the translatable subset.
    """
    controller = resolve_controller(controller)
    ctx = ctx or ControlContext(Ts=1e-4)
    if controller.kind not in KERNEL_MODULES:
        raise ParameterError(f"codegen: controller {controller.name!r} has no C kernel")
    if controller.velocity.method == "ideal":
        raise ParameterError(
            f"{controller.name}.velocity.method = 'ideal': the true velocity is not measurable "
            "on a machine (analysis only); use 'lowpass' or 'levant'"
        )
    if isinstance(command_filters, dict | str) or not isinstance(command_filters, Sequence):
        raise ParameterError(
            f"command_filters = {command_filters!r}: must be a list of filters "
            "({kind: notch|low-pass, ...})"
        )
    filters = tuple(
        filter_from_dict(f, f"command_filters[{i}]") for i, f in enumerate(command_filters)
    )
    packed, _ = pack_filters(filters, ctx.Ts)
    check_coefficients(packed, float32)
    module, kernel = KERNEL_MODULES[controller.kind]
    compiled = controller.compile(ctx)
    _check_values(compiled, module, float32)
    if filters and (compiled.window_index < 0 or "u_max" not in module.LAYOUT):
        raise ParameterError(
            f"command_filters: controller {controller.name!r} has no clip window "
            "(u_low, u_high in its state) for a filter chain"
        )
    prefix = c_name(name or controller.name)
    emitter = _Emitter(prefix, float32, controller, module, kernel, compiled,
                       (packed, filters) if filters else None)  # fmt: skip
    record = {
        "servogantry": package_version(),
        "controller": {"name": controller.name, **controller.model_dump(mode="json")},
        "context": {
            "Ts": ctx.Ts,
            "axis": ctx.axis.model_dump(mode="json"),
            "friction": _friction_record(ctx.friction),
        },
        "precision": "float32" if float32 else "float64",
        **({"command_filters": [filter_record(f) for f in filters]} if filters else {}),
        **({"source": source} if source else {}),
    }
    header, c_source = emitter.emit(record)  # a kernel outside the subset fails first
    _check_products(controller, compiled, module, kernel, float32)
    return GeneratedCode(
        name=prefix,
        header=header,
        source=c_source,
        compiled=compiled,
        signal_names=tuple(module.SIGNALS),
        param_fields=emitter.param_fields,
        float32=float32,
        record=record,
        command_filters=filters,
        filters=packed,
    )
