"""The Gymnasium environments (servogantry.envs): API, same physics, vectorised stepping.

Spec: docs/envs.md. The physics is the simulator's: an episode's commands replayed
through ``simulate`` (an ``OpenLoopCommand``) give the environment's trajectory, and a
residual environment with zero actions is the base controller's ``simulate`` run;
both to 1e-12 m (measured: bit for bit, the same compiled per-sample helpers).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import servogantry as sg
import servogantry.envs  # registers the environments
from servogantry.controllers import OpenLoopCommand
from servogantry.envs import ENV_IDS, AxisVectorEnv
from servogantry.models.base import ParameterError

#: Agreement of a replay with the environment [m] (the issue's bound).
REPLAY_TOL = 1e-12
#: Short episodes keep the suite fast.
DURATION = 0.05


def _run(env, actions):
    """Step ``env`` with ``actions(k)`` to the episode's end; the last step's 5-tuple."""
    k = 0
    while True:
        out = env.step(actions(k))
        k += 1
        if out[2] or out[3]:
            return out, k


def _replay_kwargs(env, info, duration):
    sc = env.unwrapped.stage_scenario()
    kw = sc.simulate_kwargs()
    kw.update(duration=duration, sensor=sc.sensor.replace(seed=info["sensor_seed"]))
    return kw


def test_both_environments_are_registered_on_import():
    for env_id in ENV_IDS:
        assert env_id in gym.registry


# the observation is SI and unbounded by design (docs/envs.md): the checker's warning about
# infinite Box bounds is expected, and so is its advice on actions in volts, not [-1, 1]
@pytest.mark.filterwarnings("ignore:.*Box (observation|action) space:UserWarning")
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"action": "residual", "base": "asmc-integral", "decimation": 10,
         "observe_velocity": True, "observe_state": True,
         "randomize": {"axis.M": {"uniform": [0.9, 1.1]}, "friction.Fc": {"normal": [1.0, 0.05]}}},
    ],
    ids=["command", "residual-randomised"],
)  # fmt: skip
@pytest.mark.slow
def test_check_env_passes_on_the_axis_environment(options):
    env = gym.make("servogantry/Axis-v0", scenario="sine", duration=DURATION, **options)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.filterwarnings("ignore:.*Box (observation|action) space:UserWarning")
@pytest.mark.slow
def test_check_env_passes_on_a_flexible_stage_with_a_notch():
    env = gym.make("servogantry/Axis-v0", scenario="flexible-notch", duration=DURATION,
                   action="residual", base="asmc-integral")  # fmt: skip
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.filterwarnings("ignore:.*Box (observation|action) space:UserWarning")
def test_check_env_passes_on_the_gantry_environment():
    env = gym.make("servogantry/Gantry-v0", scenario="circle", duration=DURATION)
    check_env(env.unwrapped, skip_render_check=True)


def test_spaces_hold_what_the_docs_list():
    env = gym.make("servogantry/Axis-v0", duration=DURATION, observe_velocity=True,
                   observe_state=True)  # fmt: skip
    assert env.observation_space.shape == (9,)
    assert env.observation_space.dtype == np.float64
    u_max = sg.Axis().u_max
    assert env.action_space.low[0] == -u_max and env.action_space.high[0] == u_max
    obs, _ = env.reset(seed=0)
    ref = sg.Sine().sample(np.array([0.0]))[0]
    assert obs[1:4] == pytest.approx(ref, abs=0.0)  # r, r', r'' at t = 0
    assert obs[4] == 0.0 and tuple(obs[6:9]) == (0.0, 0.0, 0.0)  # no command yet, at rest
    residual = gym.make("servogantry/Axis-v0", duration=DURATION, action="residual",
                        residual_limit=0.5)  # fmt: skip
    assert residual.action_space.high[0] == 0.5


@pytest.mark.parametrize(
    "randomize",
    [{}, {"sensor.noise_rms": {"uniform": [1e-8, 2e-8]}, "axis.M": {"uniform": [0.8, 1.2]}}],
    ids=["nominal", "noisy-randomised"],
)
def test_commands_replayed_through_simulate_reproduce_the_episode(randomize):
    env = gym.make("servogantry/Axis-v0", scenario="sine", duration=0.2, record=True,
                   decimation=7, randomize=randomize)  # fmt: skip
    _check_replay(env, 0.5)


def test_law_commands_replayed_reproduce_a_flexible_stage_with_a_notch():
    # the extended path: the actions are the law's commands, the notch shapes them
    env = gym.make("servogantry/Axis-v0", scenario="flexible-notch", duration=0.2, record=True,
                   decimation=7)  # fmt: skip
    _check_replay(env, 0.05)


def _check_replay(env, amplitude):
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    (_, _, terminated, truncated, info), steps = _run(
        env, lambda k: rng.uniform(-amplitude, amplitude, 1)
    )
    assert truncated and not terminated and steps == int(np.ceil(2000 / 7))
    log = env.unwrapped.episode_log()
    assert log["command"].size == 2000
    replay = sg.simulate(OpenLoopCommand(command=tuple(log["law_command"])),
                         **_replay_kwargs(env, info, 0.2))  # fmt: skip
    assert np.max(np.abs(replay["command"] - log["command"])) <= 1e-12  # applied, filtered
    assert replay.success
    for name in ("position", "velocity", "z"):
        assert np.max(np.abs(replay[name] - log[name])) <= REPLAY_TOL, name


@pytest.mark.parametrize(
    ("scenario", "base"),
    [("sine", "pid"), ("sine", "asmc"), ("sine", "asmc-integral"), ("mismatch", "asmc"),
     ("flexible-notch", "pid"), ("flexible", "asmc-integral")],
)  # fmt: skip
def test_a_zero_residual_is_the_base_controllers_run(scenario, base):
    # flexible and flexible-notch take the simulator's extended path (two-mass stage, notch)
    env = gym.make("servogantry/Axis-v0", scenario=scenario, duration=0.2, record=True,
                   action="residual", base=base)  # fmt: skip
    env.reset(seed=4)
    (_, _, terminated, truncated, info), _ = _run(env, lambda k: np.zeros(1))
    assert truncated or terminated  # the bare flexible stage may go unstable: the same stop
    log = env.unwrapped.episode_log()
    sc = env.unwrapped.stage_scenario()
    run = sg.simulate(sc.controller(base), **_replay_kwargs(env, info, 0.2))
    assert run.status.name == info["status"] and run["position"].size == log["position"].size
    assert np.max(np.abs(run["position"] - log["position"])) <= REPLAY_TOL
    assert np.max(np.abs(run["command"] - log["command"])) <= 1e-12
    # the episode metrics are the comparison's metrics of that run
    m = sg.tracking_metrics(run)
    assert info["episode_metrics"]["rms_error"] == pytest.approx(m["rms_error"], rel=1e-12)


def test_the_return_of_the_pid_alone_is_minus_its_error_ratio():
    # reward of the docs: the episode return is -(RMS e / e_s)^2 - lambda TV / TV_s; over the
    # scenario's whole duration on the nominal stage, the PID alone is the scale itself
    env = gym.make("servogantry/Axis-v0", scenario="sine", action="residual", base="pid",
                   decimation=100)  # fmt: skip
    env.reset(seed=0)
    total = 0.0
    while True:
        _, r, te, tr, info = env.step(np.zeros(1))
        total += r
        if te or tr:
            break
    scales = env.unwrapped.scales
    m = info["episode_metrics"]
    lam = env.unwrapped.config.activity_weight
    expected = -((m["rms_error"] / scales.error) ** 2) - lam * m["u_total_variation_per_s"] / (
        scales.activity
    )
    assert total == pytest.approx(expected, rel=1e-9)
    # the scenario's PID is the protocol-1 PID on its own stage: the error ratio is near 1
    assert (m["rms_error"] / scales.error) == pytest.approx(1.0, rel=0.2)


def test_reset_with_a_seed_repeats_the_randomised_draws_and_the_noise():
    opts = {"duration": DURATION, "randomize": {"axis.M": {"uniform": [0.5, 2.0]}}}
    a = gym.make("servogantry/Axis-v0", **opts)
    b = gym.make("servogantry/Axis-v0", **opts)
    _, ia = a.reset(seed=11)
    _, ib = b.reset(seed=11)
    assert ia["randomized"] == ib["randomized"] and ia["sensor_seed"] == ib["sensor_seed"]
    assert 0.5 <= ia["randomized"]["axis.M"] <= 2.0
    assert ia["randomized"]["axis.M"] == a.unwrapped.stage_scenario().axis.M
    _, ic = a.reset(seed=12)
    assert ic["randomized"] != ia["randomized"]
    # the controller's nominal model is the scenario's, never the draw: the packed gains
    # of a residual base (designed on the nominal mass) stay as the true mass is drawn
    r = gym.make("servogantry/Axis-v0", action="residual", base="asmc", **opts)
    r.reset(seed=1)
    gains, mass = r.unwrapped.bank.CP[0].copy(), r.unwrapped.stage_scenario().axis.M
    r.reset(seed=2)
    assert mass != r.unwrapped.stage_scenario().axis.M
    assert np.array_equal(r.unwrapped.bank.CP[0], gains)
    assert r.unwrapped.bank.AP[0, 0] == r.unwrapped.stage_scenario().axis.M  # the true mass


def test_a_diverging_run_terminates_with_the_penalty():
    env = gym.make("servogantry/Axis-v0", duration=1.0, failure_penalty=5.0)
    env.reset(seed=0)
    (_, reward, terminated, truncated, info), _ = _run(env, lambda k: np.full(1, 10.0))
    assert terminated and not truncated
    assert info["status"] == "POSITION_LIMIT" and reward < -5.0


def test_bad_options_are_refused_naming_the_field():
    with pytest.raises(ParameterError, match="decimation"):
        gym.make("servogantry/Axis-v0", decimation=0)
    with pytest.raises(ParameterError, match="action"):
        gym.make("servogantry/Axis-v0", action="torque")
    with pytest.raises(ParameterError, match=r"randomize\.gains\.pid\.kp: only the true plant"):
        gym.make("servogantry/Axis-v0", randomize={"gains.pid.kp": {"uniform": [1, 2]}})
    with pytest.raises(ParameterError, match="Gantry-v0"):
        gym.make("servogantry/Axis-v0", scenario="circle")
    with pytest.raises(ParameterError, match="Axis-v0"):
        gym.make("servogantry/Gantry-v0", scenario="sine")


def test_the_vector_environment_steps_each_stage_as_the_single_one():
    # tolerance: none; the same compiled step, one row of the bank each
    n = 3
    vec = gym.make_vec("servogantry/Axis-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       duration=DURATION, action="residual", decimation=5)  # fmt: skip
    assert isinstance(vec, AxisVectorEnv)  # one bank, not N Python environments
    obs, _ = vec.reset(seed=5)
    singles = []
    for i in range(n):
        env = gym.make("servogantry/Axis-v0", duration=DURATION, action="residual", decimation=5)
        env.unwrapped.reset(seed=0)
        env.unwrapped.bank.reset(0, np.random.default_rng((5, i)))  # the vector's draw
        singles.append(env.unwrapped)
    for i in range(n):
        assert np.array_equal(obs[i], singles[i].bank.OBS[0])
    rng = np.random.default_rng(1)
    for _ in range(4):
        a = rng.uniform(-0.2, 0.2, (n, 1))
        obs, rew, *_ = vec.step(a)
        for i in range(n):
            o, r, *_ = singles[i].step(a[i])
            assert np.array_equal(obs[i], o) and rew[i] == r


def test_the_vector_environment_autoresets_on_the_next_step():
    vec = AxisVectorEnv(num_envs=2, duration=0.001, decimation=5)  # 10 samples: 2 steps
    vec.reset(seed=0)
    vec.step(np.zeros((2, 1)))
    _, _, te, tr, info = vec.step(np.zeros((2, 1)))
    assert tr.all() and not te.any()
    assert set(info["final_metrics"][0]) >= {"rms_error", "u_total_variation_per_s"}
    obs, rew, te, tr, info = vec.step(np.ones((2, 1)))  # the reset step: action ignored
    assert (rew == 0.0).all() and not (te | tr).any() and (info["time"] == 0.0).all()
    assert (obs[:, 4] == 0.0).all()  # no command yet
    with pytest.raises(ParameterError, match="num_envs"):
        AxisVectorEnv(num_envs=0)


def test_the_gantry_environment_contours_from_the_paths_start():
    env = gym.make("servogantry/Gantry-v0", scenario="circle", duration=DURATION,
                   action="residual")  # fmt: skip
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (10,) and env.action_space.shape == (2,)
    start = env.unwrapped.path.sample(np.array([0.0]))[0, :, 0]
    assert (obs[0], obs[5]) == pytest.approx(tuple(start), abs=2e-7)  # the encoders on the path
    (_, _, _, truncated, info), _ = _run(env, lambda k: np.zeros(2))
    assert truncated and set(info["episode_metrics"]) == {"x", "y"}
    # the PID pair, as simulate_gantry runs it: contour error small against the radius
    assert info["episode_metrics"]["x"]["max_error"] < 1e-4
