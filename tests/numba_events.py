"""The source of a numba compile-event listener, for the scripts tests run in fresh
processes: it appends each compiled function's name to ``compiled``."""

COMPILED_LISTENER = """
from numba.core import event

compiled = []

class Listener(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__name__)

    def on_end(self, ev):
        pass

event.register("numba:compile", Listener())
"""
