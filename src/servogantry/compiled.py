"""numba options shared by the hot path (plant, engine, controller kernels).

``error_model="numpy"`` drops the zero-division checks of Python semantics
(a division by zero gives inf or NaN, which the engine reports as
divergence); ``cache=True`` keeps compiled code on disk between processes.
"""

#: Options of every compiled hot-path function.
HOT = {"cache": True, "error_model": "numpy"}
#: :data:`HOT` for small helpers inlined into their callers at the numba IR level.
INLINE = {**HOT, "inline": "always"}
