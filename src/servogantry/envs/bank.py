"""N stages of one scenario as the compiled step's arrays: reset, step, observe, reward.

A :class:`StageBank` holds every array :func:`~servogantry.envs.kernel.step_stages`
reads and writes, for ``N`` stages of one scenario, allocated once. Resetting
stage ``i`` draws its randomised parameters and its sensor-noise seed from a
generator, builds its loop arrays with the simulator's own
:func:`~servogantry.simulation.engine.prepare_axis` and copies them into row ``i``,
so a stage starts exactly as :func:`~servogantry.simulation.simulate` would. A
scenario with flexible dynamics or command filters takes the simulator's extended
path (:mod:`~servogantry.envs.kernel_extended`), as ``simulate`` does.

Observation of stage ``i`` at sample ``k`` (float64; what a controller on the
machine sees): encoder position ``y_k`` [m], reference ``r, r', r''`` at ``t_k``
[m, m/s, m/s^2], the last command ``u_(k-1)`` [V]; then the velocity estimate
[m/s] if asked, then the hidden state ``x1, x2, z`` [m, m/s, m] if asked.

Reward of a step (samples ``k`` of the step, ``N`` samples in an episode,
``e_k = x1(t_k) - r(t_k)`` the true tracking error of the comparison's metrics):

    r = -sum_k e_k^2 / (N e_s^2) - lambda sum_k |u_k - u_(k-1)| / (N Ts TV_s)

so an episode's return is ``-(RMS e / e_s)^2 - lambda TV(u) / TV_s``: with the
scales of the comparison, ``e_s`` the RMS error and ``TV_s`` twice the total
variation of ``u`` per second (the equal-activity budget of protocol 2) of the
protocol-1 PID on the scenario's nominal stage. The PID alone scores about
``-1 - lambda / 2`` on its nominal stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from servogantry.controllers import PID
from servogantry.controllers.filters import pack_filters
from servogantry.controllers.velocity import VELOCITY_STATE_SIZE
from servogantry.envs.config import EnvConfig
from servogantry.envs.kernel import (
    PARALLEL_FROM,
    STEP_SUMS,
    observe,
    sense_first,
    step_stages,
    step_stages_parallel,
)
from servogantry.envs.kernel_extended import (
    sense_first_extended,
    step_extended_stages,
    step_extended_stages_parallel,
)
from servogantry.models.base import ParameterError
from servogantry.models.flexible_plant import EXT_WORK_ROWS
from servogantry.models.plant import METHODS, N_STATES, WORK_ROWS, is_lugre_with_sines
from servogantry.simulation.engine import check_work, prepare_axis, simulate
from servogantry.simulation.engine.extended import prepare_extended
from servogantry.simulation.metrics import (
    ACCUMULATOR_SIZE,
    finish_metrics,
    steady_start_index,
    tracking_metrics,
)
from servogantry.simulation.results import Status
from servogantry.simulation.scenario import Scenario
from servogantry.sweeps.spec import Distribution, parse_distribution, with_value
from servogantry.tuning.tuner import nominal_scenario

__all__ = ["RewardScales", "StageBank", "reward_scales"]

#: Controller signal slots per stage (every built-in controller logs fewer).
MAX_SIGNALS = 16
#: Closed-loop position limit of a stage [m] (as :func:`simulate`'s default).
POSITION_LIMIT = 1.0
#: Paths the randomisation may touch (the true plant only).
RANDOM_ROOTS = ("axis", "friction", "disturbance", "sensor")


@dataclass(frozen=True)
class RewardScales:
    """The reward's scales: RMS error ``e_s`` [m] and total variation ``TV_s`` [V/s]."""

    error: float
    activity: float


def reward_scales(scenario: Scenario) -> RewardScales:
    """The protocol-1 PID's RMS error and twice its TV of ``u`` on the nominal stage."""
    nominal = nominal_scenario(scenario)
    m = tracking_metrics(simulate(PID(), **nominal.simulate_kwargs()))
    if not (m["rms_error"] > 0.0 and m["u_total_variation_per_s"] > 0.0):
        raise ParameterError(
            f"scenario {scenario.name!r}: the PID's RMS error {m['rms_error']:.3g} m and TV u "
            f"{m['u_total_variation_per_s']:.3g} V/s must be > 0 to scale the reward"
        )
    return RewardScales(m["rms_error"], 2.0 * m["u_total_variation_per_s"])


def _distributions(randomize: dict) -> dict[str, Distribution]:
    out = {}
    for path, spec in randomize.items():
        root = path.split(".")[0]
        if root not in RANDOM_ROOTS:
            raise ParameterError(
                f"randomize.{path}: only the true plant is randomised; a path starts with "
                f"{', '.join(RANDOM_ROOTS)}"
            )
        out[path] = parse_distribution(spec, f"randomize.{path}")
    return out


class StageBank:
    """The arrays of ``num`` stages of ``config.scenario`` (module docstring).

    Parameters
    ----------
    config : EnvConfig
        The environment's options.
    scenario : Scenario
        The scenario (loaded from ``config.scenario``), a single-axis one.
    num : int
        Number of stages, >= 1.
    reference : ndarray, shape (n, 3), optional
        The reference [m, m/s, m/s^2] at the sample instants, in place of the
        scenario's trajectory (one axis of a 2-D path); the stage then starts at
        its first position, as :func:`~servogantry.simulation.simulate_gantry` does.
    randomize : dict, optional
        In place of ``config.randomize`` (the paths of this axis).
    """

    def __init__(
        self, config: EnvConfig, scenario: Scenario, num: int,
        reference: np.ndarray | None = None, randomize: dict | None = None,
    ) -> None:  # fmt: skip
        self.config = config
        self.scenario = scenario
        self.num = num
        self.keep_log = reference is not None  # a gantry axis: the contour needs the samples
        # a gantry axis starts on the path (as simulate_gantry), a single axis at 0 (as simulate)
        self.x0 = float(reference[0, 0]) if reference is not None else 0.0
        # flexible dynamics or command filters: the simulator's extended path
        self.extended = not scenario.dynamics.is_rigid or bool(scenario.command_filters)
        parallel = num >= PARALLEL_FROM
        if self.extended:
            self._kernel = step_extended_stages_parallel if parallel else step_extended_stages
        else:
            self._kernel = step_stages_parallel if parallel else step_stages
        self.Ts = scenario.Ts
        duration = config.duration or scenario.duration
        self.n = max(1, round(duration / self.Ts))
        self.residual = config.action == "residual"
        self.controller = scenario.controller(config.base) if self.residual else None
        self.distributions = _distributions(config.randomize if randomize is None else randomize)
        self.tree = scenario.model_dump()
        check_work(
            f"environment ({num} stages of {self.n} samples)",
            samples=self.n,
            values=num * (1 + (4 if config.record else 0)) + 3,
        )
        first = self._prepare(scenario, seed=0, reference=reference)
        self.reference = first.ref[None, :, :].copy()  # one reference for every stage
        self.u_max = float(first.axis.u_max)
        self._allocate(first)

    # -- allocation and reset ---------------------------------------------------------

    def _prepare(self, sc: Scenario, seed: int, reference: np.ndarray | None):
        """The simulator's loop arrays of one stage (``reference``: sampled already)."""
        return prepare_axis(
            self.controller, sc.trajectory, self.n, self.Ts, axis=sc.axis, friction=sc.friction,
            sensor=sc.sensor.replace(seed=seed), disturbance=sc.disturbance,
            integrator=sc.integrator,
            # the controller's model: the scenario's, never a randomised draw
            nominal_axis=self.scenario.nominal_axis or self.scenario.axis,
            nominal_friction=self.scenario.nominal_friction or self.scenario.friction,
            reference=reference, initial_state=(self.x0, 0.0, 0.0),
        )  # fmt: skip

    def _allocate(self, run) -> None:
        N, n = self.num, self.n
        ap, fp, dp = run.plant_arrays()
        self.widths = (ap.size, fp.size, dp.size, run.cp.size, run.cs.size)
        self.X = np.zeros((N, N_STATES))
        self.AP, self.FP, self.DP = (np.zeros((N, a.size)) for a in (ap, fp, dp))
        self.REF_ROW = np.zeros(N, dtype=np.int64)
        # each stage's noise sequence (8 bytes a sample), or one zero row for noise-free stages
        noisy = self.scenario.sensor.noise_rms > 0 or any(
            p.startswith("sensor.noise_rms") for p in self.distributions
        )
        self.NOISE = np.zeros((N if noisy else 1, n))
        self.Q = np.zeros(N)
        self.DELAY = np.zeros((N, run.delay_buf.size))
        self.NDELAY = np.zeros(N, dtype=np.int64)
        self.KIND = np.full(N, run.kind, dtype=np.int64)
        self.CP = np.zeros((N, run.cp.size))
        self.CS = np.zeros((N, run.cs.size))
        self.VP = np.zeros((N, run.vp.size))
        self.VSTATE = np.zeros((N, VELOCITY_STATE_SIZE))
        self.SIG = np.zeros((N, MAX_SIGNALS))
        self.WORK = np.zeros((N, WORK_ROWS, N_STATES))
        self.METHOD = np.zeros(N, dtype=np.int64)
        self.SUBSTEPS = np.zeros(N, dtype=np.int64)
        self.MAX_RATE = np.zeros(N)
        self.POS_LIMIT = np.full(N, POSITION_LIMIT)
        self.LUGRE_SINES = np.zeros(N, dtype=np.bool_)
        self.RESIDUAL = np.full(N, self.residual, dtype=np.bool_)
        self.ACTION = np.zeros(N)
        self.Y = np.zeros(N)
        self.V = np.zeros(N)
        self.U_PREV = np.zeros(N)
        self.ACC = np.zeros((N, ACCUMULATOR_SIZE))
        steady = steady_start_index(run.times, self.scenario.steady_after)  # as the comparison's
        self.STEADY = np.full(N, steady, dtype=np.int64)
        self.SUMS = np.zeros((N, STEP_SUMS))
        self.STATUS = np.zeros(N, dtype=np.int64)
        self.DONE = np.zeros(N, dtype=np.int64)
        self.EVALS = np.zeros((N, 1), dtype=np.int64)
        self.LOG = np.zeros((N, n if self.config.record or self.keep_log else 0, 5))
        if self.extended:
            self._allocate_extended(run)
        self.WEIGHTS = np.zeros(3)
        self.OBS_FLAGS = np.array(
            [self.config.observe_velocity, self.config.observe_state], dtype=np.int64
        )
        self.SKIP = np.zeros(N, dtype=np.bool_)
        self.OBS = np.zeros((N, self.observation_size()))
        self.REWARD = np.zeros(N)
        self.seeds = np.zeros(N, dtype=np.int64)
        self.parameters: list[dict] = [{} for _ in range(N)]

    def _allocate_extended(self, run) -> None:
        """The extended path's arrays (its state replaces ``X``)."""
        N, sc = self.num, self.scenario
        self.ffp, self.ffs0 = pack_filters(list(sc.command_filters), self.Ts)
        xp, _, wi, _ = prepare_extended(run, self.Ts, sc.dynamics)
        self.X = np.zeros((N, run.x.size))
        self.XP = np.zeros((N, xp.size))
        self.XV = np.zeros((N, 3))
        self.HIST = np.zeros((N, self.n + 1))
        self.FFP = np.tile(self.ffp, (N, 1))
        self.FFS = np.tile(self.ffs0, (N, 1))
        self.WI = np.full(N, wi, dtype=np.int64)
        self.U_LAW = np.zeros(N)
        self.WORK = np.zeros((N, EXT_WORK_ROWS, run.x.size))

    def draw(self, rng: np.random.Generator) -> tuple[Scenario, dict]:
        """A scenario with this bank's randomised values drawn, and the values."""
        if not self.distributions:
            return self.scenario, {}
        tree, values = self.tree, {}
        for path, dist in self.distributions.items():
            value = dist.draw(rng, 1)[0]
            values[path] = value
            tree = with_value(tree, path.split("."), value)
        try:
            return Scenario(**tree), values
        except ParameterError as err:
            raise ParameterError(
                f"randomize: the draw {values} is not a valid stage: {err}"
            ) from None

    def reset(self, i: int, rng: np.random.Generator) -> None:
        """Start stage ``i`` afresh: new draws and noise seed from ``rng``."""
        sc, values = self.draw(rng)
        seed = int(rng.integers(0, 2**63 - 1))
        run = self._prepare(sc, seed, self.reference[0])
        ap, fp, dp = run.plant_arrays()
        if (ap.size, fp.size, dp.size, run.cp.size, run.cs.size) != self.widths:
            raise ParameterError("randomize: a draw changed the friction or disturbance model")
        if self.extended:
            xp, substeps, _, u_law = prepare_extended(run, self.Ts, sc.dynamics)
            self.XP[i], self.U_LAW[i], self.SUBSTEPS[i] = xp, u_law, substeps
            self.FFS[i] = self.ffs0
            self.HIST[i] = 0.0
        self.X[i] = run.x
        self.AP[i], self.FP[i], self.DP[i] = ap, fp, dp
        if self.NOISE.shape[0] > 1:
            self.NOISE[i] = run.noise
        self.Q[i] = run.sensor.resolution
        self.DELAY[i] = 0.0
        self.NDELAY[i] = run.delay_buf.size - 1
        self.CP[i], self.CS[i], self.VP[i] = run.cp, run.cs, run.vp
        self.VSTATE[i] = 0.0
        self.SIG[i] = 0.0
        self.METHOD[i] = METHODS[run.integrator.method]
        if not self.extended:
            self.SUBSTEPS[i] = run.substeps
        self.MAX_RATE[i] = run.integrator.max_rate_step
        self.LUGRE_SINES[i] = is_lugre_with_sines.py_func(fp, dp)
        self.ACTION[i] = 0.0
        self.U_PREV[i] = 0.0
        self.ACC[i] = 0.0
        self.STATUS[i] = 0
        self.DONE[i] = 0
        self.EVALS[i] = 0
        self.seeds[i] = seed
        self.parameters[i] = {"values": values, "sensor_seed": seed, "scenario": sc}
        if self.extended:
            sense_first_extended(i, self.X, self.XP, self.XV, self.NOISE, self.Q, self.DELAY,
                                 self.NDELAY, self.VP, self.VSTATE, self.Y, self.V)  # fmt: skip
        else:
            sense_first(
                i, self.Ts, self.X, self.AP, self.FP, self.DP, self.reference, self.NOISE,
                self.Q, self.DELAY, self.NDELAY, self.VP, self.VSTATE, self.Y, self.V,
            )  # fmt: skip
        self.observe(i)

    # -- stepping ---------------------------------------------------------------------

    def set_scales(self, scales: RewardScales) -> None:
        """The reward's weights from the scales (module docstring)."""
        c = self.config
        self.WEIGHTS[:] = (
            1.0 / (self.n * scales.error**2),
            c.activity_weight / (self.n * self.Ts * scales.activity),
            c.failure_penalty,
        )

    def step(self, actions: np.ndarray, skip: np.ndarray | None = None) -> None:
        """Hold ``actions`` [V] (one per stage) for ``decimation`` samples, all stages
        but those ``skip`` marks; then :attr:`OBS` and :attr:`REWARD` hold the result."""
        self.ACTION[:] = actions
        self.SKIP[:] = False if skip is None else skip
        if self.extended:
            self._kernel(
                self.config.decimation, self.n, self.Ts, self.X, self.AP, self.FP, self.DP,
                self.XP, self.XV, self.reference, self.REF_ROW, self.NOISE, self.Q, self.DELAY,
                self.NDELAY, self.KIND, self.CP, self.CS, self.WI, self.U_LAW, self.FFP,
                self.FFS, self.VP, self.VSTATE, self.SIG, self.HIST, self.WORK, self.METHOD,
                self.SUBSTEPS, self.MAX_RATE, self.POS_LIMIT, self.RESIDUAL, self.ACTION,
                self.Y, self.V, self.U_PREV, self.ACC, self.STEADY, self.SUMS, self.STATUS,
                self.DONE, self.EVALS, self.LOG, self.WEIGHTS, self.OBS_FLAGS, self.SKIP,
                self.OBS, self.REWARD,
            )  # fmt: skip
            return
        self._kernel(
            self.config.decimation, self.n, self.Ts, self.X, self.AP, self.FP, self.DP,
            self.reference, self.REF_ROW, self.NOISE, self.Q, self.DELAY, self.NDELAY,
            self.KIND, self.CP, self.CS, self.VP, self.VSTATE, self.SIG, self.WORK,
            self.METHOD, self.SUBSTEPS, self.MAX_RATE, self.POS_LIMIT, self.LUGRE_SINES,
            self.RESIDUAL, self.ACTION, self.Y, self.V, self.U_PREV, self.ACC, self.STEADY,
            self.SUMS, self.STATUS, self.DONE, self.EVALS, self.LOG, self.WEIGHTS,
            self.OBS_FLAGS, self.SKIP, self.OBS, self.REWARD,
        )  # fmt: skip

    def observation_size(self) -> int:
        """Length of one stage's observation."""
        return 5 + int(self.config.observe_velocity) + 3 * int(self.config.observe_state)

    def observe(self, i: int) -> None:
        """Stage ``i``'s observation into ``OBS[i]`` (after a reset)."""
        observe(i, self.n, self.X, self.reference[0], self.Y, self.V, self.U_PREV, self.DONE,
                self.OBS_FLAGS, self.OBS[i])  # fmt: skip

    def terminated(self) -> np.ndarray:
        """Stages stopped by a failure (a ``Status`` other than OK)."""
        return self.STATUS != 0

    def truncated(self) -> np.ndarray:
        """Stages that reached the end of the episode."""
        return (self.n <= self.DONE) & (self.STATUS == 0)

    def status(self, i: int) -> Status:
        """Stage ``i``'s ``Status``."""
        return Status(int(self.STATUS[i]))

    def episode_metrics(self, i: int) -> dict[str, float]:
        """Stage ``i``'s metrics so far, as the comparison's (RMS error, TV u, ...)."""
        return finish_metrics(self.ACC[i], int(self.DONE[i]), self.Ts)
