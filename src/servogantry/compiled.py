"""numba options shared by the hot path (plant, engine, controller kernels).

``error_model="numpy"`` drops the zero-division checks of Python semantics
(a division by zero gives inf or NaN, which the engine reports as
divergence); ``cache=True`` keeps compiled code on disk between processes;
``nogil=True`` releases the GIL while compiled code runs, so that a command's
other work (loading the figures' libraries, writing traces) goes on in a
thread beside a simulation.

Importing this module also registers a listener for numba's compile events
(:class:`_CompilationListener`): the first compilation in a process says so
(:class:`~servogantry.errors.CompilationNotice`), each one logs its time.
"""

import logging
import sys
import time
import warnings

from numba.core import event

from servogantry.errors import CompilationNotice

#: Options of every compiled hot-path function.
HOT = {"cache": True, "error_model": "numpy", "nogil": True}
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


def _outside_level() -> int:
    """The ``stacklevel`` of the caller's first frame outside servogantry and numba, seen
    from the function that calls this one (the line a warning then points at)."""
    frame, level = sys._getframe(1), 1
    while frame is not None and frame.f_globals.get("__name__", "").partition(".")[0] in (
        "servogantry", "numba", "contextlib"
    ):  # fmt: skip
        frame, level = frame.f_back, level + 1
    return level


class _CompilationListener(event.Listener):
    """Says when compiled code is compiled (a numba cache miss), once per process with a
    :class:`~servogantry.errors.CompilationNotice`, and logs how long each compilation took.

    numba reports every compilation of a dispatcher, nested ones (the callees of a loop)
    included; the outermost one's start and end frame the wait a user sees."""

    def __init__(self) -> None:
        self.depth = 0
        self.started = 0.0
        self.name = ""
        self.noticed = False
        self.registered = False

    def on_start(self, ev: event.Event) -> None:
        self.depth += 1
        if self.depth > 1:
            return
        dispatcher = ev.data.get("dispatcher")
        func = getattr(dispatcher, "py_func", None)
        self.name = f"{getattr(func, '__module__', '?')}.{getattr(func, '__qualname__', '?')}"
        self.started = time.perf_counter()
        # the notice promises a disk cache: a kernel compiled per process (one that holds
        # a C function's address, say) compiles without it
        cached = type(getattr(dispatcher, "_cache", None)).__name__ != "NullCache"
        if cached and not self.noticed and self.name.startswith("servogantry."):
            self.noticed = True
            warnings.warn(
                CompilationNotice(
                    f"compiling {self.name} and what it calls: the first use after an install "
                    "takes a few seconds (on 2 cores about 3-10 s); the code is then cached "
                    "on disk for every later call and process"
                ),
                stacklevel=_outside_level(),
            )

    def on_end(self, ev: event.Event) -> None:
        self.depth -= 1
        if self.depth == 0 and self.name.startswith("servogantry."):
            LOG.info("compiled %s in %.2f s", self.name, time.perf_counter() - self.started)


#: Logs compilations (``logging.getLogger("servogantry")``, INFO).
LOG = logging.getLogger("servogantry")
_LISTENER = _CompilationListener()


def announce_compilation() -> None:
    """Register the listener of first compilations with numba (once; every module with
    compiled code calls it, or imports this module's options, which calls it)."""
    if not _LISTENER.registered:
        event.register("numba:compile", _LISTENER)
        _LISTENER.registered = True


announce_compilation()
