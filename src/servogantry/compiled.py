"""numba options shared by the hot path (plant, engine, controller kernels).

``error_model="numpy"`` drops the zero-division checks of Python semantics
(a division by zero gives inf or NaN, which the engine reports as
divergence); ``cache=True`` keeps compiled code on disk between processes.
"""

#: Options of every compiled hot-path function.
HOT = {"cache": True, "error_model": "numpy"}
#: :data:`HOT` plus inlining at the numba IR level. It costs compile time on an
#: empty cache (every call site is compiled anew), and LLVM inlines small
#: callees anyway, so it is kept for the few helpers where it was measured to
#: pay (the Dormand-Prince stages: about 15 % per run).
INLINE = {**HOT, "inline": "always"}
