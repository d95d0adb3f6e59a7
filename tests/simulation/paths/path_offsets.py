"""Points offset from a path by a known distance (test helper)."""

from __future__ import annotations

import numpy as np

OFFSETS = (-3e-5, -1e-6, 1e-6, 3e-5)  # [m], both sides of the path


def _normal_offset(ref: np.ndarray, d: float) -> np.ndarray:
    """Reference points (n, 2, 3) moved by ``d`` along the left normal of their velocity."""
    v = ref[:, :, 1]
    speed = np.hypot(*v.T)
    normal = np.column_stack([-v[:, 1], v[:, 0]]) / speed[:, None]
    return ref[:, :, 0] + d * normal
