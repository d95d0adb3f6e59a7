"""Scenarios: a plant, a reference and the controllers to compare, from YAML or built in.

Built-ins follow docs/scenarios.md. A scenario file is YAML (safe loader)
with the keys of :class:`Scenario`; unknown keys and bad values are
rejected with a message naming the key and the allowed values. Friction
models are given as ``{model: lugre, sigma0: ..., ...}`` and trajectories as
``{kind: sine, amplitude: ..., ...}``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import Field, field_serializer, field_validator, model_validator

from servogantry.controllers import CONTROLLERS, Controller
from servogantry.controllers.filters import CommandFilter, Notch, filter_from_dict
from servogantry.models.base import ParameterError, Params, describe_value
from servogantry.models.dynamics import Dynamics, TwoMass
from servogantry.models.files import read_yaml_mapping
from servogantry.models.friction import FRICTION_MODELS, FrictionModel, LuGre
from servogantry.models.parameters import Axis, Disturbance, Sensor, y_axis
from servogantry.simulation.catalogue import BUILTIN_LISTING
from servogantry.simulation.engine import Integrator
from servogantry.simulation.gantry import Coupling
from servogantry.simulation.motion_metrics import MotionSettings
from servogantry.simulation.paths import TRAJECTORIES_2D, Circle, Trajectory2D
from servogantry.simulation.scenario_parts import check_dynamics_fit, tagged, untag
from servogantry.simulation.trajectories import TRAJECTORIES, PointToPoint, Sine, Trajectory

_PARAM_FIELDS: dict[str, type[Params]] = {
    "axis": Axis,
    "nominal_axis": Axis,
    "sensor": Sensor,
    "disturbance": Disturbance,
    "integrator": Integrator,
    "axis_y": Axis,
    "nominal_axis_y": Axis,
    "sensor_y": Sensor,
    "disturbance_y": Disturbance,
    "coupling": Coupling,
    "motion": MotionSettings,
    "dynamics": Dynamics,
}

#: Fields that only matter for a 2-D (gantry) trajectory.
GANTRY_FIELDS = ("axis_y", "friction_y", "nominal_axis_y", "nominal_friction_y", "sensor_y",
                 "disturbance_y", "coupling", "contour_window")  # fmt: skip
_ALL_TRAJECTORIES = {**TRAJECTORIES, **TRAJECTORIES_2D}
#: A scenario name (its output folder): letters, digits, '-', '_', '.'.
_NAME = re.compile(r"[\w.-]{1,100}")


class Scenario(Params):
    """One benchmark scenario (every field optional; defaults of docs/scenarios.md).

    Parameters
    ----------
    name : str
        Identifier (output folder name).
    description : str
        One line for listings.
    duration : float
        Simulated time [s]; > 0.
    Ts : float
        Control period [s]; > 0.
    trajectory : Trajectory or Trajectory2D
        Reference, ``{kind: sine|point-to-point|..., ...}``; a 2-D kind
        (``circle``, ``path``, ``lissajous``, ...) makes it a gantry scenario.
    axis : Axis
        True stage.
    friction : FrictionModel
        True friction, ``{model: lugre|dahl|stribeck|coulomb_viscous, ...}``.
    nominal_axis, nominal_friction : optional
        The controllers' model (default: the true values).
    sensor, disturbance, integrator : parameter sets
        Encoder, external force, plant integration.
    controllers : sequence of str
        Controllers to compare, names of ``servogantry.controllers.CONTROLLERS``.
    gains : dict
        Per-controller parameter overrides, ``{asmc: {l0: 20.0}, pid: {...}}``.
    steady_after : float
        Start of the "steady" window of the metrics [s]; >= 0.
    axis_y, friction_y, nominal_axis_y, nominal_friction_y, sensor_y, disturbance_y
        The Y axis of a gantry scenario (X uses the fields above); defaults:
        the Y stage of docs/scenarios.md, LuGre, a 0.1 µm encoder with seed 1.
    coupling : Coupling
        Inertial cross-coupling of the gantry axes (default none).
    contour_window : float
        Window after each velocity reversal for ``reversal_peak`` [s]; > 0.
    motion : MotionSettings
        How the motion metrics are taken: moving window [s], settling band [-, m].
    dynamics : Dynamics
        What the stage has beyond the rigid body: a two-mass stage, further
        modes, an actuator lag and delay (:mod:`servogantry.models.dynamics`);
        default none (single-axis scenarios only).
    command_filters : sequence of filters
        Loop-shaping filters on every controller's command before the clip,
        ``[{kind: notch, frequency_hz: 300}, {kind: low-pass, ...}]``
        (:mod:`servogantry.controllers.filters`); default none.
    """

    name: str = "custom"
    description: str = ""
    duration: float = Field(10.0, gt=0, le=1e5, description="simulated time [s]")
    Ts: float = Field(1e-4, gt=0, le=1.0, description="control period [s]")
    trajectory: Trajectory | Trajectory2D = Field(default_factory=Sine)
    axis: Axis = Field(default_factory=Axis)
    friction: FrictionModel = Field(default_factory=LuGre)
    nominal_axis: Axis | None = None
    nominal_friction: FrictionModel | None = None
    sensor: Sensor = Field(default_factory=Sensor)
    disturbance: Disturbance = Field(default_factory=Disturbance)
    integrator: Integrator = Field(default_factory=Integrator)
    controllers: tuple[str, ...] = ("pid", "smc", "asmc", "asmc-integral")
    gains: dict[str, dict[str, Any]] = Field(default_factory=dict)
    steady_after: float = Field(1.0, ge=0, description="steady-state window start [s]")
    axis_y: Axis = Field(default_factory=y_axis)
    friction_y: FrictionModel = Field(default_factory=LuGre)
    nominal_axis_y: Axis | None = None
    nominal_friction_y: FrictionModel | None = None
    sensor_y: Sensor = Field(default_factory=lambda: Sensor(seed=1))
    disturbance_y: Disturbance = Field(default_factory=Disturbance)
    coupling: Coupling = Field(default_factory=Coupling)
    contour_window: float = Field(0.1, gt=0, description="reversal window [s]")
    motion: MotionSettings = Field(default_factory=MotionSettings)
    dynamics: Dynamics = Field(default_factory=Dynamics)
    command_filters: tuple[CommandFilter, ...] = ()

    @field_validator("trajectory", mode="before")
    @classmethod
    def _trajectory(cls, v):
        return tagged(v, "kind", _ALL_TRAJECTORIES, "trajectory")

    @model_validator(mode="before")
    @classmethod
    def _coupled_gantry_integrates_with_rk4(cls, data):
        """No ``integrator`` given and an active ``coupling``: RK4 (the coupled
        gantry's only scheme) instead of the default Dormand-Prince 5."""
        if isinstance(data, dict) and data.get("integrator") is None and "coupling" in data:
            coupling = data["coupling"]
            if isinstance(coupling, dict):
                coupling = _PARAM_FIELDS["coupling"].from_dict(coupling)
            if getattr(coupling, "active", False):
                data = {**data, "integrator": Integrator(method="rk4")}
        return data

    @field_validator(
        "friction", "nominal_friction", "friction_y", "nominal_friction_y", mode="before"
    )
    @classmethod
    def _friction(cls, v, info):
        return tagged(v, "model", FRICTION_MODELS, info.field_name)

    @field_validator(
        "axis", "nominal_axis", "sensor", "disturbance", "integrator", "axis_y",
        "nominal_axis_y", "sensor_y", "disturbance_y", "coupling", "dynamics", mode="before",
    )  # fmt: skip
    @classmethod
    def _params(cls, v, info):
        return _PARAM_FIELDS[info.field_name].from_dict(v) if isinstance(v, dict) else v

    @field_validator("command_filters", mode="before")
    @classmethod
    def _filters(cls, v):
        if isinstance(v, list | tuple):
            return tuple(filter_from_dict(f, f"command_filters[{i}]") for i, f in enumerate(v))
        return v

    @model_validator(mode="after")
    def _dynamics_fit(self) -> Scenario:
        check_dynamics_fit(self.dynamics, self.command_filters, self.axis, self.Ts,
                           self.is_gantry)  # fmt: skip
        return self

    @field_serializer("command_filters")
    def _ser_filters(self, filters):
        return [{"kind": f.kind, **f.model_dump()} for f in filters]

    @field_validator("name")
    @classmethod
    def _plain_name(cls, v: str) -> str:
        # the name is the output folder under runs/: no path, no "..", nothing hidden
        if not (_NAME.fullmatch(v) and ".." not in v and not v.startswith(".")):
            raise ValueError(
                f"name = {describe_value(v)}: must be a plain name of letters, digits, '-', "
                "'_' and '.' (at most 100 characters, no '/', not starting with '.', no '..')"
            )
        return v

    @model_validator(mode="after")
    def _known_controllers(self) -> Scenario:
        allowed = ", ".join(sorted(CONTROLLERS))
        if not self.controllers:
            raise ValueError(f"controllers: at least one controller is needed, from {allowed}")
        for name in self.controllers:
            if name not in CONTROLLERS:
                raise ValueError(f"controllers: {describe_value(name)} is not one of {allowed}")
        for name, overrides in self.gains.items():
            if name not in CONTROLLERS:
                shown = describe_value(name)
                raise ValueError(f"gains.{shown}: {shown} is not one of {allowed}")
            if any(not isinstance(k, str) for k in overrides):
                raise ValueError(f"gains.{name}: every key must be a parameter name (a string)")
            try:
                CONTROLLERS[name](**overrides)  # validate now, before anything runs
            except ParameterError as err:
                raise ValueError(f"gains.{name}: {err}") from None
        return self

    @field_serializer("trajectory")
    def _ser_trajectory(self, t):
        return untag(t, "kind", t.kind)

    @field_serializer("friction", "nominal_friction", "friction_y", "nominal_friction_y")
    def _ser_friction(self, f: FrictionModel | None):
        if f is None:
            return None
        name = next(k for k, c in FRICTION_MODELS.items() if type(f) is c)
        return untag(f, "model", name)

    def controller(self, name: str) -> Controller:
        """The controller ``name`` with this scenario's gain overrides."""
        return CONTROLLERS[name](**self.gains.get(name, {}))

    @property
    def is_gantry(self) -> bool:
        """True for a 2-D trajectory (run on the X-Y gantry)."""
        return isinstance(self.trajectory, Trajectory2D)

    def gantry_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`servogantry.simulation.gantry.simulate_gantry`."""
        return {
            "trajectory": self.trajectory,
            "duration": self.duration,
            "Ts": self.Ts,
            "axes": (self.axis, self.axis_y),
            "frictions": (self.friction, self.friction_y),
            "sensors": (self.sensor, self.sensor_y),
            "disturbances": (self.disturbance, self.disturbance_y),
            "nominal_axes": (self.nominal_axis, self.nominal_axis_y),
            "nominal_frictions": (self.nominal_friction, self.nominal_friction_y),
            "coupling": self.coupling,
            "integrator": self.integrator,
            "metadata": {"scenario": self.name},
        }

    def simulate_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`servogantry.simulation.simulate`."""
        if self.is_gantry:
            raise ParameterError(
                f"scenario {self.name!r} has a 2-D trajectory: use gantry_kwargs()"
            )
        return {
            "trajectory": self.trajectory,
            "duration": self.duration,
            "Ts": self.Ts,
            "axis": self.axis,
            "friction": self.friction,
            "sensor": self.sensor,
            "disturbance": self.disturbance,
            "integrator": self.integrator,
            "nominal_axis": self.nominal_axis,
            "nominal_friction": self.nominal_friction,
            "metadata": {"scenario": self.name},
            **self.extended_kwargs(),
        }

    def extended_kwargs(self) -> dict[str, Any]:
        """``dynamics`` and ``command_filters`` for :func:`~servogantry.simulation.simulate`,
        only those set (a rigid scenario's keyword arguments stay what they were)."""
        out: dict[str, Any] = {}
        if not self.dynamics.is_rigid:
            out["dynamics"] = self.dynamics
        if self.command_filters:
            out["command_filters"] = self.command_filters
        return out

    def to_yaml(self, exclude: tuple[str, ...] = ()) -> str:
        """The scenario as YAML (readable by :func:`load_scenario`), without the top-level
        keys ``exclude``."""
        data = self.model_dump(mode="json", exclude_none=True)
        for key in (*exclude, *(() if self.is_gantry else GANTRY_FIELDS)):
            data.pop(key, None)
        if self.dynamics.is_rigid:
            data.pop("dynamics", None)
        if not self.command_filters:
            data.pop("command_filters", None)
        return yaml.safe_dump(data, sort_keys=False)


def _listed(name: str) -> dict[str, Any]:
    """The name, duration and description of a built-in scenario (its catalogue entry)."""
    return BUILTIN_LISTING[name]._asdict()


def _builtin() -> dict[str, Scenario]:
    nominal = LuGre()
    flexible = Dynamics(
        two_mass=TwoMass(motor_mass=0.8, load_mass=0.2, frequency_hz=300.0, damping_ratio=0.02)
    )
    return {
        s.name: s
        for s in (
            Scenario(
                **_listed("sine"),
            ),
            Scenario(
                **_listed("slow-sine"),
                trajectory=Sine(amplitude=10e-6, frequency=1.0),
            ),
            Scenario(
                **_listed("point-to-point"),
                trajectory=PointToPoint(),
            ),
            Scenario(
                **_listed("mismatch"),
                axis=Axis(M=1.2),
                friction=nominal.replace(
                    beta0=1.5 * nominal.beta0,
                    beta1=0.5 * nominal.beta1,
                    Fc=1.5 * nominal.Fc,
                    Fs=1.5 * nominal.Fs,
                ),
                nominal_axis=Axis(),
                nominal_friction=nominal,
            ),
            Scenario(
                **_listed("flexible"),
                dynamics=flexible,
            ),
            Scenario(
                **_listed("flexible-notch"),
                dynamics=flexible,
                command_filters=(Notch(frequency_hz=300.0, width=0.3, depth_db=-40.0),),
            ),
            Scenario(
                **_listed("circle"),
                trajectory=Circle(radius=2e-3, frequency=0.5),
            ),
        )
    }


BUILTIN_SCENARIOS: dict[str, Scenario] = _builtin()


#: Keys a parameter file (``servogantry run --params``) may set.
PARAMETER_FILE_KEYS = ("axis", "friction", "nominal_axis", "nominal_friction", "sensor",
                       "disturbance")  # fmt: skip


def apply_parameter_file(scenario: Scenario, path: str | Path) -> Scenario:
    """The scenario with a parameter file's plant sections applied.

    A parameter file (written by ``servogantry identify`` or by hand) is YAML
    with any of ``PARAMETER_FILE_KEYS``, each a mapping like the scenario
    file's; its fields override the scenario's (a ``friction`` with another
    ``model`` replaces it whole). ``axis`` and ``friction`` describe the
    stage: unless the file also gives ``nominal_axis``/``nominal_friction``,
    they become the controllers' model as well. Other top-level keys (e.g.
    ``identification`` metadata) are ignored.

    Parameters
    ----------
    scenario : Scenario
        The scenario to update.
    path : str or Path
        The YAML parameter file.

    Returns
    -------
    Scenario
    """
    data = read_yaml_mapping(Path(path), "parameter file")
    changes = {k: data[k] for k in PARAMETER_FILE_KEYS if k in data}
    if not changes:
        raise ParameterError(
            f"parameter file {str(path)!r}: none of the keys {', '.join(PARAMETER_FILE_KEYS)}"
        )
    base = scenario.model_dump()
    for key in ("axis", "friction", "sensor", "disturbance"):
        new = changes.get(key)
        if not isinstance(new, dict):
            continue
        same_model = key != "friction" or new.get("model", base[key]["model"]) == base[key]["model"]
        changes[key] = {**base[key], **new} if same_model else new
    for key in ("axis", "friction"):
        if key in changes and f"nominal_{key}" not in changes:
            changes[f"nominal_{key}"] = None
    return Scenario(**{**base, **changes})


def load_scenario(source: str | Path) -> Scenario:
    """A built-in scenario by name, or a YAML scenario file.

    Parameters
    ----------
    source : str or Path
        A name of ``BUILTIN_SCENARIOS`` or the path of a ``.yaml`` file.

    Returns
    -------
    Scenario

    Raises
    ------
    ParameterError
        Unknown name, unreadable file, invalid YAML or invalid contents; the
        message names the key and the allowed values.
    """
    text = str(source)
    if text in BUILTIN_SCENARIOS:
        return BUILTIN_SCENARIOS[text]
    path = Path(source)
    if path.suffix.lower() not in {".yaml", ".yml"} and not path.exists():
        raise ParameterError(
            f"scenario {text!r}: not a built-in ({', '.join(BUILTIN_SCENARIOS)}) "
            "and not a .yaml file"
        )
    data = read_yaml_mapping(path, "scenario file")
    data.setdefault("name", plain_name(path.stem))
    return Scenario(**data)


def plain_name(stem: str) -> str:
    """A file stem as a scenario name: characters other than letters, digits, '-', '_'
    and '.' become '_' (a file ``my run.yaml`` is scenario ``my_run``)."""
    name = re.sub(r"[^\w.-]", "_", stem)[:100].lstrip(".").replace("..", "_")
    return name or "custom"
