"""Consistent filtering of the inverse fit: the friction columns low-passed like the force.

The inverse-dynamics fit (:mod:`.inverse_dynamics`) low-passes the force
without phase shift. A force step at a start from rest or at a reversal is
smeared by that filter over about ``1 / cutoff``; evaluated at the filtered
velocity, the smear reads as friction at higher speeds. With
``filter_columns=True`` the model's columns are computed from the unfiltered
velocity and filtered by the same filter, so the model is smeared alike.
"""

from __future__ import annotations

import numpy as np

from servogantry.identification.fitting.checks import lowpass

__all__ = ["FilteredColumns", "filtered_design"]


class FilteredColumns:
    """The friction columns of the unfiltered velocity, low-passed like the force.

    ``filt(sign(v))``, ``filt(sign(v) exp(-(v/vs)^2))``, ``filt(v)`` (per direction
    when asymmetric) at the kept samples ``index``: the filter smears a jump of the
    force (at a start or a reversal) and the model's columns alike, instead of
    evaluating the friction at the smeared velocity. Linear in the columns, so
    only the ``vs`` terms are filtered again per ``vs`` (cached).
    """

    def __init__(self, v_raw, index, cutoff_hz, Ts):
        self.v, self.index, self.fc, self.Ts = v_raw, index, cutoff_hz, Ts
        self._cache: dict = {}

    def subset(self, mask: np.ndarray) -> FilteredColumns:
        """The same columns at the kept samples ``index[mask]`` (shared cache)."""
        out = FilteredColumns(self.v, self.index[mask], self.fc, self.Ts)
        out._cache = self._cache
        return out

    def _filtered(self, key, make):
        if key not in self._cache:
            if len(self._cache) > 64:  # the vs of a long search: drop the oldest
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = lowpass(make(), self.fc, self.Ts)
        return self._cache[key][self.index]

    def get(self, name: str, vs: float) -> np.ndarray:
        """Filtered column ``name`` (``sign, pos, neg, moving, v, v_pos, v_neg``, ``e_`` + one)."""
        v = self.v
        raw = {
            "sign": lambda: np.sign(v),
            "pos": lambda: (v > 0).astype(np.float64),
            "neg": lambda: (v < 0).astype(np.float64),
            "moving": lambda: (v != 0).astype(np.float64),
            "v": lambda: v,
            "v_pos": lambda: v * (v > 0),
            "v_neg": lambda: v * (v < 0),
        }
        if name.startswith("e_"):
            base = raw[name[2:]]
            return self._filtered((name, vs), lambda: base() * np.exp(-((v / vs) ** 2)))
        return self._filtered(name, raw[name])


def filtered_design(names, a: np.ndarray, vs: float, columns: FilteredColumns) -> np.ndarray:
    """The inverse fit's columns of the linear parameters ``names`` at ``vs``, filtered.

    ``M``: the (filtered) acceleration ``a``; the levels and viscous terms per
    direction (one set when no ``*_neg`` name); ``F0``: the filtered indicator
    of motion, the sum of the levels' columns.
    """
    sym = not any(n.endswith("_neg") for n in names)
    stribeck = "Fs" in names or "Fs_neg" in names
    p, n, pv, nv = ("sign", None, "v", None) if sym else ("pos", "neg", "v_pos", "v_neg")

    def e(x):  # filt(x exp(-(v/vs)^2))
        return columns.get("e_" + x, vs) if stribeck and vs > 0 else 0.0

    cols = {
        "M": lambda: a,
        "Fc": lambda: columns.get(p, vs) - e(p),
        "Fs": lambda: e(p),
        "viscous": lambda: columns.get(pv, vs),
        "Fc_neg": lambda: -(columns.get(n, vs) - e(n)),
        "Fs_neg": lambda: -e(n),
        "viscous_neg": lambda: columns.get(nv, vs),
        "F0": lambda: columns.get("moving", vs),
    }
    return np.column_stack([np.broadcast_to(cols[k](), a.shape) for k in names if k != "vs"])
