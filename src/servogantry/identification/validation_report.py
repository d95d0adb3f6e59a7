"""The result of a validation (:class:`ValidationResult`), its fit measure and its figure.

The fit of a signal ``y`` by a model output ``y_m`` is the normalised RMS
error fit (as in system identification toolboxes)::

    fit = 100 (1 - ||y - y_m|| / ||y - mean(y)||)   [%]

100 % is a perfect replay, 0 % no better than the mean, negative worse. A
closed-loop replay also reports the command's relative error ``||u - u_m|| /
||u||`` (:func:`command_error`).
:mod:`servogantry.identification.validation` runs the replays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from servogantry.models.base import ParameterError
from servogantry.simulation.style import MODEL_COLOUR, TRUE_COLOUR, UM, new_figure, styled

__all__ = ["ValidationResult", "command_error", "fit_percent", "plot_validation"]


def _pair(what: str, measured, model) -> tuple[np.ndarray, np.ndarray]:
    """``measured`` and ``model`` as float64, checked 1-D of the same length >= 2."""
    y = np.asarray(measured, dtype=np.float64)
    ym = np.asarray(model, dtype=np.float64)
    if y.shape != ym.shape or y.ndim != 1 or y.size < 2:
        raise ParameterError(
            f"{what}: measured and model must be 1-D of the same length >= 2, got shapes "
            f"{y.shape} and {ym.shape}"
        )
    return y, ym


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
    y, ym = _pair("fit_percent", measured, model)
    spread = float(np.linalg.norm(y - y.mean()))
    if spread == 0.0:
        return math.nan
    return 100.0 * (1.0 - float(np.linalg.norm(y - ym)) / spread)


def command_error(measured, model) -> float:
    """Relative error ``||u - u_m|| / ||u||`` [-] of a replayed command (or force).

    Parameters
    ----------
    measured, model : array, shape (n,)
        ``u`` and ``u_m`` (same unit: V, or N for a force).

    Returns
    -------
    float
        The relative error [-] (0 a perfect replay); nan when ``u`` is all zero.
    """
    u, um = _pair("command_error", measured, model)
    size = float(np.linalg.norm(u))
    if size == 0.0:
        return math.nan
    return float(np.linalg.norm(u - um)) / size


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
    command_relative_error : float or None
        ``||u - u_m|| / ||u||`` of the command [-] (closed loop only;
        :func:`command_error`).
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
    controller : dict or None
        The replayed loop's controller, ``name`` and fields (closed loop only).
    inputs : dict
        Where the replay's inputs came from: ``reference`` (``column``,
        ``metadata`` or ``argument``), ``injection`` and ``disturbance`` (the
        record's columns, when used).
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
    command_relative_error: float | None = None
    controller: dict | None = None
    inputs: dict = field(default_factory=dict)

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
            "command_relative_error": _num(self.command_relative_error),
            "residual_rms_m": self.residual_rms,
            "samples": int(self.time.size),
            "caveat": self.caveat,
            "notes": list(self.notes),
            "controller": self.controller,
            "inputs": dict(self.inputs),
            "residual_spectrum": {
                "frequency_hz": self.frequency[::step].tolist(),
                "psd_m2_per_hz": self.residual_psd[::step].tolist(),
                "peak_frequency_hz": float(self.frequency[peak]) if self.frequency.size else None,
            },
            "record": self.provenance,
        }


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@styled
def plot_validation(result: ValidationResult, dpi: int = 100):
    """Figure: position, residual, closed-loop command and spectrum.

    Position and residual in µm against time [s]; a closed-loop replay adds
    the logged and replayed command [V]; the residual's amplitude spectral
    density [µm/√Hz] against frequency [Hz]; a caption with the fits and the
    command's relative error.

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
    closed = result.model_command is not None
    fig = new_figure(9, 10 if closed else 8, dpi)
    if closed:
        a, b, c, s = fig.subplots(4, 1, height_ratios=(2, 1, 1.2, 1.2))
    else:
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
    if closed:
        b.set(xlabel="")
        b.tick_params(labelbottom=False)
        c.sharex(a)
        c.plot(t, result.command, color=TRUE_COLOUR, lw=0.7, label="logged")
        c.plot(t, result.model_command, color=MODEL_COLOUR, lw=0.7, ls="--", label="replayed")
        c.set(xlabel="time [s]", ylabel="command [V]")
        c.legend(loc="upper right")
    keep = result.frequency > 0
    s.loglog(result.frequency[keep], np.sqrt(result.residual_psd[keep]) * UM, color=TRUE_COLOUR)
    s.set(xlabel="frequency [Hz]", ylabel="residual [µm/√Hz]")
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    cmd = result.command_fit_percent
    rel = result.command_relative_error
    caption = (
        f"Position fit {result.position_fit_percent:.2f} % (NRMSE, {result.mode}-loop replay)"
        + (f"; command fit {cmd:.2f} %" if cmd is not None else "")
        + (f"; command error {100 * rel:.2f} %" if rel is not None and math.isfinite(rel) else "")
        + f"; residual RMS {result.residual_rms * UM:.3g} µm."
    )
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.text(0.01, 0.01, caption, fontsize=8, ha="left", va="bottom")
    return fig
