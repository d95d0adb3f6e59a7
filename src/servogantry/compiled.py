"""numba options shared by the hot path (plant, engine, controller kernels).

``error_model="numpy"`` drops the zero-division checks of Python semantics
(a division by zero gives inf or NaN, which the engine reports as
divergence); ``cache=True`` keeps compiled code on disk between processes.
"""

#: Options of every compiled hot-path function.
HOT = {"cache": True, "error_model": "numpy"}
#: :data:`HOT` plus inlining at the numba IR level, for the per-sample helpers
#: of the loop and the plant steps: it saves the overhead of passing arrays
#: from one compiled function to the next (measured: 1.33x -> 1.2x the C
#: anchor, benchmarks/closed_loop.py). It costs
#: compile time on an empty cache, so the right-hand sides themselves are left
#: to LLVM (inlining them everywhere doubled the first compile to 26 s).
INLINE = {**HOT, "inline": "always"}
