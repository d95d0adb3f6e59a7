"""Model validation: replay a logged experiment on an identified model (docs/validation.md).

The fit of a signal ``y`` by a model output ``y_m`` is the normalised RMS
error fit (as in system identification toolboxes)::

    fit = 100 (1 - ||y - y_m|| / ||y - mean(y)||)   [%]

100 % is a perfect replay, 0 % no better than the mean, negative worse.
Where the model is open-loop stable (``K > 0`` and ``C + sigma2 > 0`` in
eq. (1)) the logged command is replayed open loop (zero-order hold, as the
DAC held it): then the fit is sensitive to the model. Otherwise the logged
reference goes through the logged loop (controller, gains, encoder) and the
command fit is reported too; a closed loop hides model errors (a
stabilising loop fits the position about 99.9 % for almost any model).

A record of a machine's own loop (a drive's cascade, docs/validation.md) is
replayed closed loop with that controller (``controller``; e.g.
:class:`~servogantry.controllers.Cascade` with the drive's settings) on the
record's ``reference`` column, adding its ``injection`` column [V] to the
command before the saturation and its ``disturbance`` column [N] at the plant;
then the relative command error ``||u - u_m|| / ||u||`` is reported with the
position fit. The model must carry its friction: a parameter file without a
``friction`` section is refused unless ``friction="none"`` says to replay
without any.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from servogantry.controllers import CONTROLLERS, Controller
from servogantry.identification.data import DataError, ExperimentData, load_data
from servogantry.identification.experiments.references import Multisine, VelocitySweep
from servogantry.identification.experiments.virtual import simulate_open_loop
from servogantry.identification.replay import (
    LOOPS,
    STATIC_SUBSTEP,
    TS_TOLERANCE,
    RecordReference,
    check_replay,
    record_excitation,
    replay_integrator,
)
from servogantry.identification.validation_report import (
    ValidationResult,
    command_error,
    fit_percent,
    plot_validation,
)
from servogantry.models.base import ParameterError, describe_value
from servogantry.models.friction import FRICTION_MODELS, CoulombViscous, FrictionModel
from servogantry.models.parameters import Axis, Disturbance, Sensor
from servogantry.simulation.engine import simulate
from servogantry.simulation.engine.integrator import Integrator
from servogantry.simulation.trajectories import TRAJECTORIES, Trajectory

__all__ = [
    "LOOPS",
    "MODES",
    "NO_FRICTION",
    "STATIC_SUBSTEP",
    "TS_TOLERANCE",
    "RecordReference",
    "ValidationResult",
    "check_replay",
    "command_error",
    "fit_percent",
    "plot_validation",
    "validate_model",
]

#: Replay modes: ``auto`` (open loop where the model is open-loop stable, else the
#: logged loop), ``open`` (the logged command), ``closed`` (the logged loop).
MODES = ("auto", "open", "closed")
#: Caveat attached to every closed-loop replay.
CLOSED_LOOP_CAVEAT = (
    "closed-loop replay: the loop corrects model errors, so the position fit is high "
    "(about 99.9 %) for almost any stabilising model; judge the command fit"
)
#: The ``friction`` of :func:`validate_model` (``--friction none``) that replays the model
#: without any friction (a parameter file without a friction section is refused otherwise).
NO_FRICTION = "none"
#: Length of the data window that sets the initial state of an open-loop replay [s].
INITIAL_WINDOW = 2.5e-3
_REFERENCES = {
    **TRAJECTORIES,
    **{c.kind: c for c in (Multisine, VelocitySweep)},
}


def _missing_friction(source: str) -> ParameterError:
    return ParameterError(
        f"parameters: {source} has no friction section: the replay needs the stage's friction "
        "(servogantry identify static or dynamic writes it); add one, e.g. 'friction: {model: "
        "coulomb_viscous, Fc: 12.0, sigma2: 40.0}' [N, N s/m], give it with --set "
        "friction.model=coulomb_viscous --set friction.Fc=12, or replay without friction on "
        f"purpose with friction={NO_FRICTION!r} (--friction {NO_FRICTION})"
    )


def _model(params: str | Path | Mapping, friction=None) -> tuple[Axis, FrictionModel, list[str]]:
    """(Axis, friction, notes) of a parameter file or its parsed mapping.

    Refuses a file without a friction section unless ``friction`` replaces it (a
    model, or :data:`NO_FRICTION`); a friction section without some of its model's
    fields is completed by their defaults, which the notes name."""
    from servogantry.identification.fitting import read_parameter_file
    from servogantry.simulation.scenario import Scenario

    raw = read_parameter_file(params) if isinstance(params, str | Path) else params
    if not isinstance(raw, Mapping) or not any(k in raw for k in ("axis", "friction")):
        raise ParameterError(
            f"parameters: need an axis and/or friction section (a file written by "
            f"servogantry identify), got {describe_value(raw)}"
        )
    for key in ("axis", "friction"):
        if raw.get(key) is not None and not isinstance(raw[key], Mapping):
            raise ParameterError(
                f"parameters: {key} = {describe_value(raw[key])}: must be a mapping of field: value"
            )
    if isinstance(friction, str) and friction != NO_FRICTION:
        raise ParameterError(
            f"friction = {friction!r}: must be a friction model or {NO_FRICTION!r} (no friction)"
        )
    if friction is None and raw.get("friction") is None:
        raise _missing_friction(str(params) if isinstance(params, str | Path) else "the model")
    sc = Scenario(**{k: dict(raw[k]) for k in ("axis", "friction") if raw.get(k) is not None})
    notes = []
    if friction is None:
        given = raw["friction"]
        filled = [f"{k} = {getattr(sc.friction, k)!r}" for k in type(sc.friction).model_fields
                  if k not in given and getattr(sc.friction, k) is not None]  # fmt: skip
        if filled:
            notes.append(f"friction fields not in the parameter file, their defaults used: "
                         f"{', '.join(filled)}")  # fmt: skip
        return sc.axis, sc.friction, notes
    if friction == NO_FRICTION:
        notes.append("replayed without friction (friction 'none')")
        return sc.axis, CoulombViscous.model_construct(Fc=0.0, sigma2=0.0), notes
    return sc.axis, friction, notes


def _tagged(record, key: str, registry: dict, what: str):
    if isinstance(record, Controller | Trajectory):
        return record
    if not isinstance(record, Mapping) or record.get(key) not in registry:
        raise ParameterError(
            f"{what}: {describe_value(record)} must be a mapping with {key} one of "
            f"{', '.join(sorted(registry))}"
        )
    return registry[record[key]](**{k: v for k, v in record.items() if k != key})


def _from_metadata(where: str, build):
    """``build()``, its error prefixed by ``where`` (a field of the metadata)."""
    try:
        return build()
    except (ParameterError, TypeError) as err:  # TypeError: keys that are not field names
        raise DataError(f"{where}: {err}") from None


def _open_loop_stable(axis: Axis, friction: FrictionModel) -> bool:
    """Whether ``M s^2 + (C + sigma2) s + K`` of eq. (1) has both roots in the left half plane."""
    return axis.K > 0 and axis.C + float(getattr(friction, "sigma2", 0.0)) > 0


def _initial_state(data: ExperimentData, friction: FrictionModel, replay: Mapping):
    """Logged state at the first sample, else a cubic fit to the first ``INITIAL_WINDOW``."""
    t0 = float(data.time[0])
    start = replay.get("start_time")
    start = 0.0 if start is None else float(start)
    if replay.get("initial_state") is not None and abs(t0 - start) < 0.5 * data.Ts:
        return tuple(float(x) for x in replay["initial_state"])
    n = min(max(8, round(INITIAL_WINDOW / data.Ts)), len(data))
    tau = data.time[:n] - t0
    c = np.polynomial.polynomial.polyfit(tau, data.position[:n], 3)
    x0, v0 = float(c[0]), float(c[1])
    z0 = float(friction.steady_state_z(np.array([v0]))[0]) if friction.is_dynamic else 0.0
    return x0, v0, z0


def _spectrum(residual: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.signal import welch

    f, p = welch(residual - residual.mean(), fs=1.0 / Ts, nperseg=min(residual.size, 4096))
    return f, p


def _command(data: ExperimentData, axis: Axis) -> np.ndarray:
    """The logged command [V], or the measured force over ``K_F K_u`` without one."""
    if data.command is not None:
        return data.command
    return data.force / (axis.K_F * axis.K_u)


def _ref_source(trajectory, replay: Mapping, data: ExperimentData):
    """The replay's reference and where it came from (argument, metadata, the column)."""
    if trajectory is not None:
        ref = _tagged(trajectory, "kind", _REFERENCES, "trajectory") if trajectory else None
        return ref, "argument"
    if replay.get("trajectory"):
        where = f"{data.source}: replay metadata"
        ref = _from_metadata(
            where, lambda: _tagged(replay["trajectory"], "kind", _REFERENCES, "trajectory")
        )
        return ref, "metadata"
    if data.reference is not None:
        return RecordReference(position=tuple(data.reference.tolist()), Ts=data.Ts), "column"
    return None, None


def validate_model(
    params: str | Path | Mapping,
    log: str | Path | ExperimentData,
    *,
    mode: str | None = None,
    controller: Controller | Mapping | None = None,
    trajectory: Trajectory | Mapping | None = None,
    nominal_axis: Axis | Mapping | None = None,
    axis: Axis | None = None,
    friction: FrictionModel | str | None = None,
    integrator: Integrator | None = None,
) -> ValidationResult:
    """Replay ``log`` on the model of ``params``; report the fit.

    Open loop or the logged loop as the module docstring tells.

    Parameters
    ----------
    params : path or mapping
        Parameter file (``axis``, ``friction``) as ``servogantry identify``
        writes it. Without a ``friction`` section it is refused (a
        :class:`ParameterError` saying how to give one), unless ``friction``
        replaces it.
    log : path or ExperimentData
        The logged experiment (``time`` [s], ``position`` [m], ``command``
        [V]; for a closed-loop record also ``reference`` [m] and optionally
        ``injection`` [V], ``disturbance`` [N]).
    mode : str, optional
        One of :data:`MODES`. Default ``auto`` for a log carrying the replay
        metadata of ``servogantry experiment`` or given a controller and a
        reference (the ``reference`` column counts); required otherwise.
        ``auto`` replays closed loop when the controller is given and the
        reference is the record's column, else open loop where the model is
        open-loop stable (below).
    controller : Controller or mapping with ``name``, optional
        The logged loop's controller and gains (e.g. ``Cascade(position_gain=30,
        ...)``, a drive's settings); default the replay metadata's.
    trajectory : Trajectory or mapping with ``kind``, optional
        The logged reference, ``t = 0`` at the log's first sample; default
        the replay metadata's, else the record's ``reference`` column
        (:class:`RecordReference`).
    nominal_axis : Axis or mapping, optional
        The controller's model of the stage (default: logged, else the model's axis).
    axis : Axis, optional
        Replaces the model's axis (e.g. a perturbed model).
    friction : FrictionModel or "none", optional
        Replaces the model's friction; :data:`NO_FRICTION` replays without any.
    integrator : Integrator, optional
        The closed-loop replay's plant integration; default the simulator's,
        but RK4 with sub-steps of at most :data:`STATIC_SUBSTEP` on a static
        friction model (Coulomb, Stribeck; :func:`replay_integrator`).

    Returns
    -------
    ValidationResult
    """
    data = log if isinstance(log, ExperimentData) else load_data(log)
    replay = check_replay(data)
    where = f"{data.source}: replay metadata"
    if mode is not None and mode not in MODES:
        raise ParameterError(f"mode: {mode!r} must be one of {', '.join(MODES)}")
    ctrl = None
    if controller is not None:
        ctrl = _tagged(controller, "name", CONTROLLERS, "controller") if controller else None
    elif replay.get("controller"):
        ctrl = _from_metadata(
            where, lambda: _tagged(replay["controller"], "name", CONTROLLERS, "controller")
        )
    ref, ref_from = _ref_source(trajectory, replay, data)
    own_loop = ctrl is not None and ref_from == "column"
    if mode is None:
        if not replay and not own_loop:
            raise ParameterError(
                f"mode: {data.source} carries no replay metadata (not written by servogantry "
                f"experiment) and no controller with a reference column to replay its loop; "
                f"name the mode, one of {', '.join(MODES)}"
            )
        mode = "auto"
    model_axis, model_friction, notes = _model(params, friction)
    model_axis = axis or model_axis
    nominal = nominal_axis
    if nominal is None and replay.get("nominal_axis") is not None:
        nominal = _from_metadata(f"{where} nominal_axis", lambda: Axis(**replay["nominal_axis"]))
    elif isinstance(nominal, Mapping):
        nominal = Axis(**nominal)
    nominal_friction = replay.get("nominal_friction")
    if nominal_friction is not None:
        nominal_friction = _from_metadata(
            where,
            lambda: _tagged(nominal_friction, "model", FRICTION_MODELS, "nominal_friction"),
        )
    stable = _open_loop_stable(model_axis, model_friction)
    if mode == "auto":
        closed = own_loop or not (stable or ctrl is None or ref is None)
        mode = "closed" if closed else "open"
    if mode == "closed" and (ctrl is None or ref is None):
        missing = "controller" if ctrl is None else "reference (a reference column or trajectory)"
        raise ParameterError(f"mode closed: the log carries no {missing}; name it")
    sensor = None
    if replay.get("sensor") is not None:
        sensor = _from_metadata(f"{where} sensor", lambda: Sensor(**replay["sensor"]))
    inputs: dict = {}
    if mode == "open":
        if not stable:
            notes.append("the model is not open-loop stable (K > 0, C + sigma2 > 0 fail)")
        quiet = sensor.replace(noise_rms=0.0) if sensor else None
        run = simulate_open_loop(
            _command(data, model_axis), data.Ts, model_axis, model_friction, sensor=quiet,
            initial_state=_initial_state(data, model_friction, replay),
        )  # fmt: skip
        offset = 0
        added = None
    else:
        start = replay.get("start_time") if ref_from != "column" else None
        start = float(data.time[0]) if start is None else float(start)
        offset = round((float(data.time[0]) - start) / data.Ts)
        if offset < 0:
            raise DataError(f"{data.source}: log starts before the logged run's start_time")
        init = replay.get("initial_state") or _initial_state(data, model_friction, {})
        excitation, used = record_excitation(data, model_axis, offset)
        integrator = integrator or replay_integrator(model_friction, data.Ts)
        inputs = {"reference": ref_from, **used}
        try:
            run = simulate(
                ctrl, trajectory=ref, duration=(offset + len(data)) * data.Ts, Ts=data.Ts,
                axis=model_axis, friction=model_friction, sensor=sensor,
                disturbance=Disturbance.none(), nominal_axis=nominal or model_axis,
                nominal_friction=nominal_friction or model_friction,
                initial_state=tuple(init), excitation=excitation, integrator=integrator,
            )  # fmt: skip
        except ParameterError as err:
            if offset == 0:
                raise
            raise DataError(
                f"{where}: start_time = {start:.6g} s: the closed-loop replay runs from it, "
                f"{offset} samples before the log's first ({data.time[0]:.6g} s): {err}"
            ) from None
        added = None
        if data.disturbance is not None:  # not part of the drive's command
            added = data.disturbance / (model_axis.K_F * model_axis.K_u)
    if not run.success:
        notes.append(f"replay stopped: {run.message}")
    n = min(len(data), run.time.size - offset)
    if n < 2:
        raise DataError(f"{data.source}: replay failed at the start ({run.message})")
    y_model = run["measured_position"][offset : offset + n]
    y = data.position[:n]
    u_model = None
    if mode == "closed":
        u_model = run["command"][offset : offset + n].copy()
        if added is not None:
            u_model -= added[:n]
            if np.any(np.abs(run["command"][offset : offset + n]) >= model_axis.u_max):
                notes.append("the replayed command reached u_max with the disturbance added "
                             "as its equivalent voltage: the replay clipped the disturbance "
                             "there too")  # fmt: skip
    u = _command(data, model_axis)[:n]
    f, psd = _spectrum(y - y_model, data.Ts)
    return ValidationResult(
        mode=mode,
        position_fit_percent=fit_percent(y, y_model),
        command_fit_percent=(
            fit_percent(data.command[:n], u_model)
            if u_model is not None and data.command is not None
            else None
        ),
        command_relative_error=command_error(u, u_model) if u_model is not None else None,
        time=data.time[:n],
        measured=y,
        model=y_model,
        command=u,
        model_command=u_model,
        frequency=f,
        residual_psd=psd,
        source=data.source,
        provenance=data.provenance,
        caveat=CLOSED_LOOP_CAVEAT if mode == "closed" else "",
        notes=notes,
        controller=(
            {"name": ctrl.name, **ctrl.model_dump(mode="json")} if mode == "closed" else None
        ),
        inputs=inputs,
    )
