"""Model validation: replay a logged experiment on an identified model (docs/validation.md).

The fit of a signal ``y`` by a model output ``y_m`` is the normalised RMS
error fit (as in system identification toolboxes)::

    fit = 100 (1 - ||y - y_m|| / ||y - mean(y)||)   [%]

100 % is a perfect replay, 0 % no better than the mean, negative worse.
Where the model is open-loop stable (``K > 0`` and ``C + sigma2 > 0`` in
eq. (1)) the logged command is replayed open loop (zero-order hold, as the
DAC held it): then the fit is sensitive to the model. Otherwise the logged
reference goes through the logged loop (controller, gains, encoder) and the
command fit is reported too; a closed loop hides model errors (a
stabilising loop fits the position about 99.9 % for almost any model).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from servogantry.controllers import CONTROLLERS, Controller
from servogantry.identification.data import DataError, ExperimentData, load_data
from servogantry.identification.experiments.references import Multisine, VelocitySweep
from servogantry.identification.experiments.virtual import simulate_open_loop
from servogantry.identification.replay import LOOPS, TS_TOLERANCE, check_replay
from servogantry.models.base import ParameterError, describe_value
from servogantry.models.friction import FRICTION_MODELS, FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine import simulate
from servogantry.simulation.style import MODEL_COLOUR, TRUE_COLOUR, UM, new_figure, styled
from servogantry.simulation.trajectories import TRAJECTORIES, Trajectory

__all__ = [
    "LOOPS",
    "MODES",
    "TS_TOLERANCE",
    "ValidationResult",
    "check_replay",
    "fit_percent",
    "plot_validation",
    "validate_model",
]

#: Replay modes: ``auto`` (open loop where the model is open-loop stable, else the
#: logged loop), ``open`` (the logged command), ``closed`` (the logged loop).
MODES = ("auto", "open", "closed")
#: Caveat attached to every closed-loop replay.
CLOSED_LOOP_CAVEAT = (
    "closed-loop replay: the loop corrects model errors, so the position fit is high "
    "(about 99.9 %) for almost any stabilising model; judge the command fit"
)
#: Length of the data window that sets the initial state of an open-loop replay [s].
INITIAL_WINDOW = 2.5e-3
_REFERENCES = {
    **TRAJECTORIES,
    **{c.kind: c for c in (Multisine, VelocitySweep)},
}


def fit_percent(measured, model) -> float:
    """NRMSE fit [%] of ``model`` to ``measured`` (module docstring).

    ``100 (1 - ||y - y_m|| / ||y - mean y||)``.

    Parameters
    ----------
    measured, model : array, shape (n,)
        ``y`` and ``y_m`` (same unit).

    Returns
    -------
    float
        The fit [%]; nan when ``y`` is constant.
    """
    y = np.asarray(measured, dtype=np.float64)
    ym = np.asarray(model, dtype=np.float64)
    if y.shape != ym.shape or y.ndim != 1 or y.size < 2:
        raise ParameterError(
            f"fit_percent: measured and model must be 1-D of the same length >= 2, got shapes "
            f"{y.shape} and {ym.shape}"
        )
    spread = float(np.linalg.norm(y - y.mean()))
    if spread == 0.0:
        return math.nan
    return 100.0 * (1.0 - float(np.linalg.norm(y - ym)) / spread)


@dataclass(frozen=True)
class ValidationResult:
    """A replay of a log on a model and its fit.

    Parameters
    ----------
    mode : str
        ``"open"`` or ``"closed"`` (the replay that ran).
    position_fit_percent : float
        Fit of the position [%] (module docstring).
    command_fit_percent : float or None
        Fit of the command [%] (closed loop only).
    time : array
        Compared sample instants [s].
    measured, model : array
        Measured and replayed position [m].
    command, model_command : array
        Logged and (closed loop) replayed command [V].
    frequency, residual_psd : array
        Welch spectrum of the position residual ``y - y_m``: [Hz], [m^2/Hz].
    source : str
        The log, for messages and titles.
    caveat : str
        Why a fit may mislead ("" if none).
    notes : list of str
        Warnings of the replay (an unstable model run open loop, a stopped run).
    provenance : dict or None
        How the log was read (files, checksums, conversions), if from a file.
    """

    mode: str
    position_fit_percent: float
    command_fit_percent: float | None
    time: np.ndarray
    measured: np.ndarray
    model: np.ndarray
    command: np.ndarray
    model_command: np.ndarray | None
    frequency: np.ndarray
    residual_psd: np.ndarray
    source: str = "data"
    caveat: str = ""
    notes: list[str] = field(default_factory=list)
    provenance: dict | None = None

    @property
    def residual_rms(self) -> float:
        """RMS of ``y - y_m`` [m]."""
        return float(np.sqrt(np.mean((self.measured - self.model) ** 2)))

    def record(self, max_points: int = 256) -> dict:
        """What ``validate.json`` holds (docs/validation.md lists the keys)."""
        step = max(1, math.ceil(self.frequency.size / max_points))
        peak = int(np.argmax(self.residual_psd[1:])) + 1 if self.frequency.size > 1 else 0
        return {
            "source": self.source,
            "mode": self.mode,
            "position_fit_percent": _num(self.position_fit_percent),
            "command_fit_percent": _num(self.command_fit_percent),
            "residual_rms_m": self.residual_rms,
            "samples": int(self.time.size),
            "caveat": self.caveat,
            "notes": list(self.notes),
            "residual_spectrum": {
                "frequency_hz": self.frequency[::step].tolist(),
                "psd_m2_per_hz": self.residual_psd[::step].tolist(),
                "peak_frequency_hz": float(self.frequency[peak]) if self.frequency.size else None,
            },
            "record": self.provenance,
        }


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _model(params: str | Path | Mapping) -> tuple[Axis, FrictionModel]:
    """(Axis, friction) of a parameter file or its parsed mapping (defaults for the rest)."""
    from servogantry.identification.fitting import read_parameter_file
    from servogantry.simulation.scenario import Scenario

    raw = read_parameter_file(params) if isinstance(params, str | Path) else params
    if not isinstance(raw, Mapping) or not any(k in raw for k in ("axis", "friction")):
        raise ParameterError(
            f"parameters: need an axis and/or friction section (a file written by "
            f"servogantry identify), got {describe_value(raw)}"
        )
    for key in ("axis", "friction"):
        if raw.get(key) is not None and not isinstance(raw[key], Mapping):
            raise ParameterError(
                f"parameters: {key} = {describe_value(raw[key])}: must be a mapping of field: value"
            )
    sc = Scenario(**{k: dict(raw[k]) for k in ("axis", "friction") if raw.get(k) is not None})
    return sc.axis, sc.friction


def _tagged(record, key: str, registry: dict, what: str):
    if isinstance(record, Controller | Trajectory):
        return record
    if not isinstance(record, Mapping) or record.get(key) not in registry:
        raise ParameterError(
            f"{what}: {describe_value(record)} must be a mapping with {key} one of "
            f"{', '.join(sorted(registry))}"
        )
    return registry[record[key]](**{k: v for k, v in record.items() if k != key})


def _from_metadata(where: str, build):
    """``build()``, its error prefixed by ``where`` (a field of the metadata)."""
    try:
        return build()
    except (ParameterError, TypeError) as err:  # TypeError: keys that are not field names
        raise DataError(f"{where}: {err}") from None


def _open_loop_stable(axis: Axis, friction: FrictionModel) -> bool:
    """Whether ``M s^2 + (C + sigma2) s + K`` of eq. (1) has both roots in the left half plane."""
    return axis.K > 0 and axis.C + float(friction.to_array()[7]) > 0


def _initial_state(data: ExperimentData, friction: FrictionModel, replay: Mapping):
    """Logged state at the first sample, else a cubic fit to the first ``INITIAL_WINDOW``."""
    t0 = float(data.time[0])
    start = replay.get("start_time")
    start = 0.0 if start is None else float(start)
    if replay.get("initial_state") is not None and abs(t0 - start) < 0.5 * data.Ts:
        return tuple(float(x) for x in replay["initial_state"])
    n = min(max(8, round(INITIAL_WINDOW / data.Ts)), len(data))
    tau = data.time[:n] - t0
    c = np.polynomial.polynomial.polyfit(tau, data.position[:n], 3)
    x0, v0 = float(c[0]), float(c[1])
    z0 = float(friction.steady_state_z(np.array([v0]))[0]) if friction.is_dynamic else 0.0
    return x0, v0, z0


def _spectrum(residual: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.signal import welch

    f, p = welch(residual - residual.mean(), fs=1.0 / Ts, nperseg=min(residual.size, 4096))
    return f, p


def _command(data: ExperimentData, axis: Axis) -> np.ndarray:
    """The logged command [V], or the measured force over ``K_F K_u`` without one."""
    if data.command is not None:
        return data.command
    return data.force / (axis.K_F * axis.K_u)


def validate_model(
    params: str | Path | Mapping,
    log: str | Path | ExperimentData,
    *,
    mode: str | None = None,
    controller: Controller | Mapping | None = None,
    trajectory: Trajectory | Mapping | None = None,
    nominal_axis: Axis | Mapping | None = None,
    axis: Axis | None = None,
    friction: FrictionModel | None = None,
) -> ValidationResult:
    """Replay ``log`` on the model of ``params``; report the fit.

    Open loop or the logged loop as the module docstring tells.

    Parameters
    ----------
    params : path or mapping
        Parameter file (``axis``, ``friction``) as ``servogantry identify`` writes it.
    log : path or ExperimentData
        The logged experiment (``time`` [s], ``position`` [m], ``command`` [V]).
    mode : str, optional
        One of :data:`MODES`. Default ``auto`` for a log carrying the replay
        metadata of ``servogantry experiment``; required otherwise.
    controller : Controller or mapping with ``name``, optional
        The logged loop's controller and gains (closed loop without metadata).
    trajectory : Trajectory or mapping with ``kind``, optional
        The logged reference, ``t = 0`` at the log's first sample (closed
        loop without metadata).
    nominal_axis : Axis or mapping, optional
        The controller's model of the stage (default: logged, else the model's axis).
    axis, friction : optional
        Replace the model's axis or friction (e.g. a perturbed model).

    Returns
    -------
    ValidationResult
    """
    data = log if isinstance(log, ExperimentData) else load_data(log)
    replay = check_replay(data)
    where = f"{data.source}: replay metadata"
    if mode is None:
        if not replay:
            raise ParameterError(
                f"mode: {data.source} carries no replay metadata (not written by servogantry "
                f"experiment); name the mode, one of {', '.join(MODES)}"
            )
        mode = "auto"
    if mode not in MODES:
        raise ParameterError(f"mode: {mode!r} must be one of {', '.join(MODES)}")
    ctrl = ref = None
    if controller is not None:
        ctrl = _tagged(controller, "name", CONTROLLERS, "controller") if controller else None
    elif replay.get("controller"):
        ctrl = _from_metadata(
            where, lambda: _tagged(replay["controller"], "name", CONTROLLERS, "controller")
        )
    if trajectory is not None:
        ref = _tagged(trajectory, "kind", _REFERENCES, "trajectory") if trajectory else None
    elif replay.get("trajectory"):
        ref = _from_metadata(
            where, lambda: _tagged(replay["trajectory"], "kind", _REFERENCES, "trajectory")
        )
    model_axis, model_friction = _model(params)
    model_axis, model_friction = axis or model_axis, friction or model_friction
    nominal = nominal_axis
    if nominal is None and replay.get("nominal_axis") is not None:
        nominal = _from_metadata(f"{where} nominal_axis", lambda: Axis(**replay["nominal_axis"]))
    elif isinstance(nominal, Mapping):
        nominal = Axis(**nominal)
    nominal_friction = replay.get("nominal_friction")
    if nominal_friction is not None:
        nominal_friction = _from_metadata(
            where,
            lambda: _tagged(nominal_friction, "model", FRICTION_MODELS, "nominal_friction"),
        )
    stable = _open_loop_stable(model_axis, model_friction)
    if mode == "auto":
        mode = "open" if stable or ctrl is None or ref is None else "closed"
    if mode == "closed" and (ctrl is None or ref is None):
        missing = "controller" if ctrl is None else "trajectory (the reference)"
        raise ParameterError(f"mode closed: the log carries no {missing}; name it")
    sensor = None
    if replay.get("sensor") is not None:
        sensor = _from_metadata(f"{where} sensor", lambda: Sensor(**replay["sensor"]))
    notes = []
    if mode == "open":
        if not stable:
            notes.append("the model is not open-loop stable (K > 0, C + sigma2 > 0 fail)")
        quiet = sensor.replace(noise_rms=0.0) if sensor else None
        run = simulate_open_loop(
            _command(data, model_axis), data.Ts, model_axis, model_friction, sensor=quiet,
            initial_state=_initial_state(data, model_friction, replay),
        )  # fmt: skip
        offset = 0
    else:
        start = replay.get("start_time")
        start = float(data.time[0]) if start is None else float(start)
        offset = round((float(data.time[0]) - start) / data.Ts)
        if offset < 0:
            raise DataError(f"{data.source}: log starts before the logged run's start_time")
        init = replay.get("initial_state") or _initial_state(data, model_friction, {})
        try:
            run = simulate(
                ctrl, trajectory=ref, duration=(offset + len(data)) * data.Ts, Ts=data.Ts,
                axis=model_axis, friction=model_friction, sensor=sensor,
                disturbance=Disturbance.none(), nominal_axis=nominal or model_axis,
                nominal_friction=nominal_friction or model_friction,
                initial_state=tuple(init),
            )  # fmt: skip
        except ParameterError as err:
            if offset == 0:
                raise
            raise DataError(
                f"{where}: start_time = {start:.6g} s: the closed-loop replay runs from it, "
                f"{offset} samples before the log's first ({data.time[0]:.6g} s): {err}"
            ) from None
    if not run.success:
        notes.append(f"replay stopped: {run.message}")
    n = min(len(data), run.time.size - offset)
    if n < 2:
        raise DataError(f"{data.source}: replay failed at the start ({run.message})")
    y_model = run["measured_position"][offset : offset + n]
    y = data.position[:n]
    u_model = run["command"][offset : offset + n] if mode == "closed" else None
    f, psd = _spectrum(y - y_model, data.Ts)
    return ValidationResult(
        mode=mode,
        position_fit_percent=fit_percent(y, y_model),
        command_fit_percent=(
            fit_percent(data.command[:n], u_model)
            if u_model is not None and data.command is not None
            else None
        ),
        time=data.time[:n],
        measured=y,
        model=y_model,
        command=_command(data, model_axis)[:n],
        model_command=u_model,
        frequency=f,
        residual_psd=psd,
        source=data.source,
        provenance=data.provenance,
        caveat=CLOSED_LOOP_CAVEAT if mode == "closed" else "",
        notes=notes,
    )


@styled
def plot_validation(result: ValidationResult, dpi: int = 100):
    """Figure: measured and replayed position, residual, spectrum.

    Position and residual in µm against time [s]; the residual's amplitude
    spectral density [µm/√Hz] against frequency [Hz]; a caption with the fits.

    Parameters
    ----------
    result : ValidationResult
        A :func:`validate_model` result.
    dpi : int
        Resolution.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(9, 8, dpi)
    a, b, s = fig.subplots(3, 1, height_ratios=(2, 1, 1.2))
    t = result.time
    a.plot(t, result.measured * UM, color=TRUE_COLOUR, lw=0.9, label="measured")
    a.plot(t, result.model * UM, color=MODEL_COLOUR, lw=0.8, ls="--",
           label=f"model ({result.mode}-loop replay)")  # fmt: skip
    a.set(ylabel="position [µm]", title=f"validation: {result.source}")
    a.legend(loc="upper right")
    b.sharex(a)
    a.tick_params(labelbottom=False)  # the time axis is named below
    b.plot(t, (result.measured - result.model) * UM, color=TRUE_COLOUR, lw=0.5)
    b.axhline(0.0, color="0.4", lw=0.8)
    b.set(xlabel="time [s]", ylabel="data - model [µm]")
    keep = result.frequency > 0
    s.loglog(result.frequency[keep], np.sqrt(result.residual_psd[keep]) * UM, color=TRUE_COLOUR)
    s.set(xlabel="frequency [Hz]", ylabel="residual [µm/√Hz]")
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    cmd = result.command_fit_percent
    caption = (
        f"Position fit {result.position_fit_percent:.2f} % (NRMSE, {result.mode}-loop replay)"
        + (f"; command fit {cmd:.2f} %" if cmd is not None else "")
        + f"; residual RMS {result.residual_rms * UM:.3g} µm."
    )
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.text(0.01, 0.01, caption, fontsize=8, ha="left", va="bottom")
    return fig
