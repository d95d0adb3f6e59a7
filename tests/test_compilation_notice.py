"""A first compilation says so, once per process; a cached kernel loads silently.

Each case runs in a fresh process with its own empty numba cache
(``NUMBA_CACHE_DIR``), compiling a small kernel of the friction module.
"""

from __future__ import annotations

import os
import subprocess
import sys

CODE = """
import logging, warnings
import numpy as np
logging.basicConfig(level=logging.INFO, format="LOG %(name)s %(message)s")
warnings.simplefilter("default")
from servogantry.models.friction import LuGre, force_response
t = np.linspace(0.0, 0.01, 11)
force_response(LuGre(), t, 1e-3 * np.ones_like(t))
force_response(LuGre(), t, 2e-3 * np.ones_like(t))  # the same kernel: nothing more to say
"""


def _run(cache, code: str = CODE) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True)  # fmt: skip
    return done.stderr


def test_the_first_compilation_warns_once_and_logs_its_time(tmp_path):
    err = _run(tmp_path)
    assert err.count("CompilationNotice: compiling servogantry.models.friction.") == 1, err
    assert "<string>:" in err  # the warning points at the caller's line, not into numba
    logged = [line for line in err.splitlines() if line.startswith("LOG servogantry compiled")]
    assert len(logged) == 1, err
    seconds = float(logged[0].rsplit(" in ", 1)[1].removesuffix(" s"))
    assert seconds > 0.0


def test_a_kernel_from_the_cache_loads_without_a_notice(tmp_path):
    _run(tmp_path)  # fills the cache
    err = _run(tmp_path)
    assert "CompilationNotice" not in err and "LOG servogantry" not in err, err


def test_the_notice_can_be_silenced(tmp_path):
    silence = 'import servogantry\nwarnings.simplefilter("ignore", servogantry.CompilationNotice)'
    code = CODE.replace('warnings.simplefilter("default")', silence)
    assert "CompilationNotice" not in _run(tmp_path, code)
