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
#: :data:`HOT` without numba's reference counting (``_nrt=False``), for sample
#: loops that allocate nothing. Every array a compiled function holds carries a
#: reference count that numba raises and lowers, an atomic read-modify-write
#: through a call, whenever a copy of it lives across a call to another compiled
#: function (the controller kernel, the plant step); the inlined per-sample
#: helpers make such copies of their array arguments, about 36 counts per sample
#: in the Dormand-Prince loop, 11-16 % of its time. The loop's arrays belong to
#: the caller, who keeps them alive for the call, so the loop needs no counts:
#: without the runtime they are neither taken in the loop nor, through the null
#: reference its arrays then carry, in the functions it calls. numba refuses to
#: compile an allocation (``np.empty``) in such a function, loudly.
LOOP = {**HOT, "_nrt": False}
