"""Sweep files: parsing, validation and expansion into runs (format: docs/sweeps.md).

A sweep file is YAML (read with :func:`read_yaml_mapping`, the project's safe
loader) naming one or more scenarios, the controllers, a grid (cartesian
product) and seeded random draws over dotted parameter paths such as
``friction.Fs`` or ``gains.asmc.l0``. :func:`load_sweep` checks everything
before anything runs: every error raises :class:`ParameterError` with a
message naming the key (``grid.friction.Fs[2]: ...``).

Expansion is deterministic: runs are numbered 0..N-1 in the order scenario,
controller, grid point (axes in file order, the last varying fastest),
random sample; the random draws come from ``numpy.random.default_rng(seed)``,
one key after another in file order, all drawn up front. A run is a light,
picklable dict (:meth:`SweepSpec.iter_runs`); :func:`build_run` turns it,
with :meth:`SweepSpec.context`, into the keyword arguments of the batch
simulator (on a Dask worker too).

One concept a module, lowest first: ``checks`` (value checks naming the
key), ``grid`` (grid axes), ``distributions`` (random keys), ``paths``
(dotted parameter paths), ``expansion`` (:class:`SweepSpec`,
:func:`build_run`) and ``schema`` (:func:`parse_sweep`, :func:`load_sweep`).
"""

from servogantry.sweeps.spec.distributions import DISTRIBUTIONS, Distribution, parse_distribution
from servogantry.sweeps.spec.expansion import FORMAT_VERSION, SweepSpec, build_run, with_value
from servogantry.sweeps.spec.grid import GRID_HELPERS
from servogantry.sweeps.spec.paths import RESERVED_COLUMNS, SweptPath, resolve_path
from servogantry.sweeps.spec.schema import CONTROLLER_MODELS, TOP_KEYS, load_sweep, parse_sweep

__all__ = [
    "CONTROLLER_MODELS",
    "DISTRIBUTIONS",
    "FORMAT_VERSION",
    "GRID_HELPERS",
    "RESERVED_COLUMNS",
    "TOP_KEYS",
    "Distribution",
    "SweepSpec",
    "SweptPath",
    "build_run",
    "load_sweep",
    "parse_distribution",
    "parse_sweep",
    "resolve_path",
    "with_value",
]
