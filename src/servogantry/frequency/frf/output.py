"""``frf.csv``, ``frf.json`` and ``bode.png`` of an FRF measurement.

``frf.csv``: one row per tone, ``frequency_hz``, ``plant_magnitude``
[m/V, linear], ``plant_phase_deg``, ``coherence``; with the loop also
``open_loop_magnitude``, ``open_loop_phase_deg`` and
``sensitivity_magnitude`` (linear); when the encoder's step is known,
``quantisation_limited`` (1: the line's output is within 26 dB of the
encoder's floor, its plant response biased by quantisation; else 0).
Phases are unwrapped along the tones, the first one in (-315, 45] degrees.

``frf.json``: ``gain_margin_db``, ``phase_margin_deg``,
``sensitivity_peak_db`` (``Ms`` [dB]), ``modulus_margin`` (``1 / Ms``),
``crossover_hz`` (null without the loop, or when none is found in the
band: an infinite margin; all null for an unstable loop),
``phase_crossover_hz``, ``sensitivity_peak_hz``, then the context
(scenario or log, controller, regime, ``Ts`` [s], ``v0`` [m/s],
``amplitude`` [V peak], ``period`` [s], ``periods``, tones, package
version), ``loop_stable``, ``oscillation`` (the check of
:mod:`~servogantry.frequency.frf.stability`), ``quantisation`` (the floor
and the flagged tones, null when the step is not known) and the
``warnings``.

``bode.png``: the plant (magnitude, phase, coherence; quantisation-limited
tones marked); with the loop also ``L`` (magnitude, phase, the margins
marked), ``|S|`` and ``|T|``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from servogantry.frequency.frf.result import FrfResult
from servogantry.simulation.style import (
    MODEL_COLOUR,
    TRUE_COLOUR,
    new_figure,
    plain_log_axis,
    save_png,
    styled,
)

if TYPE_CHECKING:
    import pandas as pd  # on first use: 0.3 s to import

__all__ = ["frf_table", "phase_deg", "plot_bode", "write_frf"]

#: Margin fields of ``frf.json``.
MARGIN_KEYS = (
    "gain_margin_db",
    "phase_margin_deg",
    "sensitivity_peak_db",
    "modulus_margin",
    "crossover_hz",
    "phase_crossover_hz",
    "sensitivity_peak_hz",
)


def phase_deg(response: np.ndarray) -> np.ndarray:
    """Phase [deg] unwrapped along the tones, the first in (-315, 45]."""
    ph = np.degrees(np.unwrap(np.angle(response)))
    if ph.size:
        ph -= 360.0 * np.ceil((ph[0] - 45.0) / 360.0)
    return ph


def _loop(result: FrfResult) -> bool:
    return result.has_loop and bool(result.context.get("report_loop", True))


def frf_table(result: FrfResult) -> pd.DataFrame:
    """The rows of ``frf.csv`` (module docstring)."""
    import pandas as pd

    cols = {
        "frequency_hz": result.frequencies_hz,
        "plant_magnitude": np.abs(result.plant),
        "plant_phase_deg": phase_deg(result.plant),
        "coherence": result.coherence,
    }
    if _loop(result):
        cols["open_loop_magnitude"] = np.abs(result.open_loop)
        cols["open_loop_phase_deg"] = phase_deg(result.open_loop)
        cols["sensitivity_magnitude"] = np.abs(result.sensitivity)
    if result.quantisation_limited is not None:
        cols["quantisation_limited"] = result.quantisation_limited.astype(int)
    return pd.DataFrame(cols)


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def frf_summary(result: FrfResult) -> dict:
    """The content of ``frf.json`` (module docstring)."""
    margins = result.margins.as_dict() if _loop(result) else dict.fromkeys(MARGIN_KEYS)
    osc = result.oscillation
    return _json_safe(
        {
            **margins,
            **result.context,
            "loop_stable": result.stable,
            "oscillation": None if osc is None else osc.as_dict(),
            "quantisation": result.quantisation,
            "warnings": list(result.warnings),
        }
    )


def _db(x: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(x), 1e-300))


@styled
def plot_bode(result: FrfResult, dpi: int = 100):
    """The figure of ``bode.png`` (module docstring): a plain Figure on an Agg canvas."""
    loop = _loop(result)
    f = result.frequencies_hz
    fig = new_figure(11 if loop else 6.5, 7.5, dpi)
    axes = fig.subplots(3, 2 if loop else 1, squeeze=False, sharex=True)
    a_mag, a_ph, a_coh = axes[:, 0]
    a_mag.plot(f, _db(result.plant), color=TRUE_COLOUR)
    flags = result.quantisation_limited
    if flags is not None and np.any(flags):
        a_mag.plot(f[flags], _db(result.plant)[flags], ".", color="0.55", markersize=4,
                   label="quantisation-limited")  # fmt: skip
        a_mag.legend(loc="lower left", fontsize=8)
    a_mag.set_ylabel("|P| [dB re 1 m/V]")
    a_mag.set_title("plant P = Y/U" + ("" if result.stable else " (unstable loop)"))
    a_ph.plot(f, phase_deg(result.plant), color=TRUE_COLOUR)
    a_ph.set_ylabel("phase of P [deg]")
    a_coh.plot(f, result.coherence, color=TRUE_COLOUR)
    a_coh.set_ylim(min(0.0, float(np.min(result.coherence))) - 0.02, 1.02)
    a_coh.set_ylabel("coherence [-]")
    bottom = [a_coh]
    if loop:
        m = result.margins
        b_mag, b_ph, b_s = axes[:, 1]
        b_mag.plot(f, _db(result.open_loop), color=MODEL_COLOUR)
        b_mag.axhline(0.0, color="0.6", linewidth=0.8)
        b_mag.set_ylabel("|L| [dB]")
        b_mag.set_title(
            f"open loop L = 1/S - 1: GM {m.gain_margin_db:.1f} dB, PM {m.phase_margin_deg:.1f} deg"
            if result.stable
            else "open loop L = 1/S - 1: unstable loop, no margins"
        )
        b_ph.plot(f, phase_deg(result.open_loop), color=MODEL_COLOUR)
        b_ph.set_ylabel("phase of L [deg]")
        for ax, x in (
            (b_mag, m.crossover_hz),
            (b_ph, m.crossover_hz),
            (b_ph, m.phase_crossover_hz),
        ):
            if np.isfinite(x):
                ax.axvline(x, color="0.6", linestyle=":", linewidth=0.8)
        for h in (-180.0, -540.0, 180.0):
            lo, hi = b_ph.get_ylim()
            if lo <= h <= hi:
                b_ph.axhline(h, color="0.6", linewidth=0.8)
        b_s.plot(f, _db(result.sensitivity), color=MODEL_COLOUR, label="|S|")
        b_s.plot(f, _db(result.complementary), color=TRUE_COLOUR, linestyle="--", label="|T|")
        b_s.set_ylabel("[dB]")
        b_s.set_title(
            f"S and T = 1 - S: Ms {m.sensitivity_peak_db:.2f} dB"
            if result.stable
            else "S and T = 1 - S of an unstable loop"
        )
        b_s.legend(loc="lower right", fontsize=8)
        bottom.append(b_s)
    for ax in axes.ravel():
        ax.set_xscale("log")
        plain_log_axis(ax.xaxis)
        ax.grid(True, which="both", alpha=0.3)
    for ax in bottom:
        ax.set_xlabel("frequency [Hz]")
    name = result.context.get("scenario") or result.context.get("source", "")
    fig.suptitle(f"FRF of {name} ({result.context.get('regime') or 'measured log'})")
    fig.tight_layout()
    return fig


def write_frf(result: FrfResult, out: str | Path, *, figures: bool = True) -> list[Path]:
    """Write ``frf.csv``, ``frf.json`` and (``figures``) ``bode.png`` into folder ``out``.

    Parameters
    ----------
    result : FrfResult
        The measurement.
    out : str or Path
        Output folder (created).
    figures : bool
        Also draw ``bode.png``.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "frf.csv", out / "frf.json"]
    frf_table(result).to_csv(files[0], index=False, float_format="%.10g", lineterminator="\n")
    files[1].write_text(json.dumps(frf_summary(result), indent=1) + "\n", encoding="utf-8")
    if figures:
        files.append(save_png(plot_bode(result), out / "bode.png"))
    return files
