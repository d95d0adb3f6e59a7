"""Who won a comparison, by how much, at what activity: the verdict.

The winner is the controller with the lowest steady RMS error (single axis:
``rms_error_steady``; gantry: ``contour_rms``) among the runs whose status is ``OK``
(:mod:`servogantry.simulation.assessment`): a saturated, unstable or stopped run is
never the winner. The ratio is the runner-up's error over the winner's, at the
protocol's footing (equal design bandwidth, protocol 1; equal control activity,
protocol 2), with both controllers' activity (RMS u, total variation of u) beside it.
When both errors are within :data:`FLOOR_MULTIPLE` times the encoder's quantisation
floor ``q / sqrt(12)``, the verdict says that the encoder cannot resolve the
difference.
"""

from __future__ import annotations

import math

from servogantry.formatting import engineering
from servogantry.simulation.assessment import Assessment

#: Both errors below this multiple of q/sqrt(12): the difference is at the encoder floor.
FLOOR_MULTIPLE = 2.0
#: How the verdict names each error metric.
METRIC_WORDS = {"rms_error_steady": "steady RMS error", "contour_rms": "contour RMS error"}
#: The footing of each protocol, as the verdict says it.
FOOTING = {
    "bandwidth": "at equal design bandwidth (protocol 1)",
    "activity": "at equal control activity (protocol 2)",
}


def _activity(metrics: dict) -> dict[str, float]:
    return {"rms_u": metrics["rms_u"], "tv_u": metrics["u_total_variation_per_s"]}


def verdict(
    protocol: str,
    errors: dict[str, float],
    activity: dict[str, dict],
    statuses: dict[str, Assessment],
    resolution: float,
    metric: str,
) -> dict:
    """The ``verdict`` of ``metrics.json``.

    Parameters
    ----------
    protocol : str
        ``"bandwidth"`` or ``"activity"``.
    errors : dict
        Each controller's error ``metric`` [m].
    activity : dict
        Each controller's metrics holding ``rms_u`` [V] and ``u_total_variation_per_s``
        [V/s] (a gantry's: the sum over the axes' RMS u in quadrature is not taken;
        the x axis's metrics stand for the activity, both axes' statuses count).
    statuses : dict
        Each controller's :class:`Assessment` (the worst over its axes).
    resolution : float
        Encoder resolution q [m] (0: no quantisation, no floor).
    metric : str
        Name of the error metric compared.

    Returns
    -------
    dict
        ``winner``, ``runner_up`` (names or None), ``metric``, ``ratio`` (runner-up's
        error over the winner's, or None), ``footing``, ``errors`` and ``activity`` of
        the two, ``encoder_floor`` [m], ``at_encoder_floor``, ``excluded``
        (controller -> status) and ``text``, the verdict in one sentence.
    """
    ok = sorted((e, n) for n, e in errors.items() if statuses[n].ok and math.isfinite(e))
    excluded = {n: statuses[n].status for n in errors if not statuses[n].ok}
    floor = resolution / math.sqrt(12.0)
    doc = {
        "winner": None, "runner_up": None, "metric": metric, "ratio": None,
        "footing": FOOTING[protocol], "errors": {}, "activity": {},
        "encoder_floor": floor, "at_encoder_floor": False, "excluded": excluded,
    }  # fmt: skip
    shut_out = (
        " (left out, not OK: " + ", ".join(f"{n} {s}" for n, s in excluded.items()) + ")"
        if excluded
        else ""
    )
    if not ok:
        doc["text"] = f"no winner: no controller's run is OK{shut_out}"
        return doc
    (e_win, win), rest = ok[0], ok[1:]
    doc.update(winner=win, errors={win: e_win}, activity={win: _activity(activity[win])})
    if not rest:
        doc["text"] = (f"{win} is the only controller whose run is OK ({METRIC_WORDS[metric]} "
                       f"{engineering(e_win, 'm')}){shut_out}")  # fmt: skip
        return doc
    e_run, runner = rest[0]
    ratio = e_run / e_win if e_win > 0 else math.inf
    at_floor = floor > 0 and max(e_win, e_run) <= FLOOR_MULTIPLE * floor
    doc.update(runner_up=runner, ratio=ratio if math.isfinite(ratio) else None,
               at_encoder_floor=at_floor)  # fmt: skip
    doc["errors"][runner] = e_run
    doc["activity"][runner] = _activity(activity[runner])
    a, b = doc["activity"][win], doc["activity"][runner]
    text = (
        f"{win} wins: {METRIC_WORDS[metric]} {engineering(e_win, 'm')}, {ratio:.3g} x lower than "
        f"{runner}'s {engineering(e_run, 'm')}, {FOOTING[protocol]}; RMS u "
        f"{engineering(a['rms_u'], 'V')} against {engineering(b['rms_u'], 'V')}, TV u "
        f"{engineering(a['tv_u'], 'V/s')} against {engineering(b['tv_u'], 'V/s')}"
    )
    if at_floor:
        text += (
            f". Caveat: both errors are within {FLOOR_MULTIPLE:g} x the encoder's "
            f"quantisation floor q/sqrt(12) = {engineering(floor, 'm')}: the encoder "
            "cannot resolve the difference, and the ratio says little"
        )
    doc["text"] = text + shut_out
    return doc
