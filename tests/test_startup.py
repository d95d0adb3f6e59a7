"""Start-up: the command line imports only what a command uses.

python-control and SciPy's signal module (about 1.5 s to import) are loaded on
first use (:mod:`servogantry.lazy`); the packages' exports load on first use
(:func:`servogantry.lazy.lazy_exports`), so importing the CLI, or the package,
loads neither numba nor pandas nor matplotlib, and the help and the scenario
list need none of them. (Their speed is measured by ``benchmarks/startup.py``.)
"""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("numba", "numpy", "pandas", "matplotlib", "scipy", "control", "scipy.signal", "pydantic")

PROBE = """
import sys, types
{code}
for name in {names!r}:
    module = sys.modules.get(name)
    state = "unloaded" if module is None or type(module) is not types.ModuleType else "loaded"
    print("PROBE", name, state, file=sys.stderr)
"""


def _loaded(code: str, names=HEAVY) -> dict[str, str]:
    done = subprocess.run([sys.executable, "-c", PROBE.format(code=code, names=names)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    probes = [line.split()[1:] for line in done.stderr.splitlines() if line.startswith("PROBE ")]
    return dict(probes)


@pytest.mark.parametrize("target", ["servogantry.cli.main", "servogantry"])
def test_importing_the_cli_or_the_package_loads_no_heavy_library(target):
    assert set(_loaded(f"import {target}").values()) == {"unloaded"}, target


@pytest.mark.parametrize("argv", [["--help"], ["scenarios"], ["run", "--help"]])
def test_the_help_and_the_scenario_list_load_no_numerical_library(argv):
    code = (f"from servogantry.cli.main import app\ntry:\n    app({argv!r})\n"
            "except SystemExit as stop:\n    assert stop.code in (0, None), stop.code")  # fmt: skip
    loaded = _loaded(code, ("numba", "numpy", "pandas", "matplotlib", "scipy"))
    assert set(loaded.values()) == {"unloaded"}, loaded


def test_a_run_loads_what_it_uses():
    code = "import servogantry\nservogantry.simulate(servogantry.PD(), duration=0.01)"
    loaded = _loaded(code, ("numba", "numpy", "matplotlib", "control", "scipy.signal"))
    assert loaded == {"numba": "loaded", "numpy": "loaded", "matplotlib": "unloaded",
                      "control": "unloaded", "scipy.signal": "unloaded"}  # fmt: skip


def test_the_friction_module_is_reached_by_its_short_name_without_an_import():
    code = "import servogantry\nprint('PROBE', servogantry.friction.__name__, 'x', file=sys.stderr)"
    assert _loaded(code, ()) == {"servogantry.models.friction": "x"}


def test_a_default_run_writes_its_outputs_without_pandas_or_python_control(tmp_path):
    code = (
        f"from servogantry.cli.main import app\ntry:\n    app(['run', '--out', {str(tmp_path)!r},"
        " '--controllers', 'pid', '--traces', 'decimated'])\nexcept SystemExit:\n    pass"
    )
    loaded = _loaded(code, ("pandas", "control", "scipy.signal", "scipy.optimize", "matplotlib"))
    assert loaded == {"pandas": "unloaded", "control": "unloaded", "scipy.signal": "unloaded",
                      "scipy.optimize": "unloaded", "matplotlib": "loaded"}  # fmt: skip
    assert (tmp_path / "traces" / "pid.parquet").exists()


def test_the_exports_are_the_modules_objects():
    import servogantry
    import servogantry.friction
    from servogantry.models import friction
    from servogantry.simulation.engine import simulate

    assert servogantry.simulate is simulate
    assert servogantry.friction is friction  # one module, two names
    assert sys.modules["servogantry.friction"] is friction
    assert servogantry.friction.LuGre is servogantry.LuGre
    assert set(servogantry.__all__) - {"__version__"} <= set(dir(servogantry))
    with pytest.raises(AttributeError):
        _ = servogantry.no_such_name


def test_an_export_that_shadows_a_submodule_is_refused(tmp_path):
    from servogantry.lazy import lazy_exports

    (tmp_path / "thing.py").write_text("")
    init = tmp_path / "__init__.py"
    init.write_text("if TYPE_CHECKING:\n    from servogantry.x.thing import thing\n")
    with pytest.raises(ImportError, match="'thing' is also a submodule's name"):
        lazy_exports("servogantry.x", str(init))


def test_the_listing_is_the_built_scenarios_and_the_names_the_registry():
    from servogantry.controllers import CONTROLLERS
    from servogantry.controllers.names import CONTROLLER_NAMES
    from servogantry.simulation.catalogue import BUILTIN_LISTING
    from servogantry.simulation.scenario import BUILTIN_SCENARIOS

    assert tuple(CONTROLLERS) == CONTROLLER_NAMES
    assert list(BUILTIN_LISTING) == list(BUILTIN_SCENARIOS)
    for name, sc in BUILTIN_SCENARIOS.items():
        assert (sc.name, sc.duration, sc.description) == tuple(BUILTIN_LISTING[name])


def test_a_lazy_module_loads_on_first_use_and_is_the_real_one():
    import control as imported  # the same module, whoever imports it

    from servogantry.frequency.frf.margins import control

    assert imported is control
    assert control.tf([1.0], [1.0, 1.0]).poles()[0] == -1.0  # the body ran on first use
