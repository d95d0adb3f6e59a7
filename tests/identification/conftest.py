"""Virtual experiments shared by the identification tests (run once per session).

Each runs the default experiment design on the simulator with the realistic
encoder ``EXPERIMENT_SENSOR`` (0.1 µm quantisation, 0.02 µm rms noise): about
1 s of wall time for the plant and static experiments, 0.05 s for the dynamic.
"""

from __future__ import annotations

import pytest
from identification_stages import AXIS, LUGRE, STRIBECK, VISCOUS

from servogantry.identification import (
    run_dynamic_experiment,
    run_plant_experiment,
    run_static_experiment,
)


@pytest.fixture(scope="session")
def plant_data():
    return run_plant_experiment(axis=AXIS, friction=LUGRE)


@pytest.fixture(scope="session")
def viscous_plant_data():
    return run_plant_experiment(axis=AXIS, friction=VISCOUS)


@pytest.fixture(scope="session")
def static_data():
    return run_static_experiment(axis=AXIS, friction=VISCOUS)


@pytest.fixture(scope="session")
def dynamic_data():
    return run_dynamic_experiment(axis=AXIS, friction=VISCOUS)


@pytest.fixture(scope="session")
def stribeck_static_data():
    return run_static_experiment(axis=AXIS, friction=STRIBECK)


@pytest.fixture(scope="session")
def stribeck_dynamic_data():
    return run_dynamic_experiment(axis=AXIS, friction=STRIBECK)


@pytest.fixture(scope="session")
def rack_record():
    """The rack-and-pinion kind of log (real_traits.rack_sweep, seed 0): 0.5 s at 2 kHz."""
    from real_traits import rack_sweep

    return rack_sweep(0)


@pytest.fixture(scope="session")
def gantry_record():
    """A closed-loop traverse log (real_traits.gantry_traverses, seed 0): 60 s at 1 kHz, ~3 s."""
    from real_traits import gantry_traverses

    return gantry_traverses(0)
