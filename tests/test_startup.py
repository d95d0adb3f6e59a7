"""Start-up: the command line imports only what a command uses.

python-control and SciPy's signal module (about 1.5 s to import) are loaded on
first use (:mod:`servogantry.lazy`): importing the CLI, or the package, leaves
them unloaded, and the frequency layer still gets the real modules when it
needs them.
"""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import sys, types
import {target}
for name in ("control", "scipy.signal"):
    module = sys.modules.get(name)
    print(name, "unloaded" if module is None or type(module) is not types.ModuleType else "loaded")
"""


def _loaded(target: str) -> dict[str, str]:
    done = subprocess.run([sys.executable, "-c", PROBE.format(target=target)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    return dict(line.split() for line in done.stdout.splitlines())


def test_the_cli_and_the_package_leave_python_control_and_scipy_signal_unloaded():
    for target in ("servogantry.cli.main", "servogantry"):
        assert _loaded(target) == {"control": "unloaded", "scipy.signal": "unloaded"}, target


def test_a_lazy_module_loads_on_first_use_and_is_the_real_one():
    import control as imported  # the same module, whoever imports it

    from servogantry.frequency.frf.margins import control

    assert imported is control
    assert control.tf([1.0], [1.0, 1.0]).poles()[0] == -1.0  # the body ran on first use
