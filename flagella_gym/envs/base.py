"""Shared machinery of the swimmer environments: actions, observations, stepping, rendering.

A concrete env (:mod:`.swim`, :mod:`.chemotaxis`) adds its task: what it places at reset, its
reward and its termination.  Units: lengths in L (flagellum length), time in τ.

Actions (Box [-1, 1]^k, one entry per name in ``actions``, in this order):

* ``activity``  -- μa = μa_base · activity_span^a   (log-scaled around the base value)
* ``viscosity`` -- Sp = Sp_base · viscosity_span^a  (log-scaled)
* ``asymmetry`` -- C = max_curvature · a            (static curvature; steers)

Out-of-bound actions are clipped; NaN or inf raise ValueError.  Each action is held for
``control_interval`` τ of simulated time.

Observation (float32 Box, bounds ±5; egocentric -- no lab position):

* γ at ``sensors`` points s = 1/K, 2/K, … 1, divided by 2 rad;
* if ``observe_motors``: n⁺ and n⁻ at the same points (in [0, 1]);
* if ``observe_params``: the action currently applied (in [-1, 1]);
* task extras (chemotaxis: log concentration at the head and its change).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np

from ..numerics.solver import SolverFailure
from ..parameters import SwimmerParams, check_range, default_swimmer_params, physical_controls
from ..rungs import START_PHASES, Swimmer, get_rung
from ..simulation.options import SolverOptions
from .task import Task, head_of, planar_norm

__all__ = ["SwimmerEnv", "ACTION_NAMES"]

ACTION_NAMES = ("activity", "viscosity", "asymmetry")
OBS_BOUND = 5.0


#: The envs' base swimmer unless ``params`` is given (the bull-sperm set at Sp = 1).
default_params = default_swimmer_params


class SwimmerEnv(gym.Env):
    """Base class; see the module docstring for actions and observations.

    Args:
        model: the rung: "chemoeh" (full elastohydrodynamics) or "decoupled" (RD beat +
            rigid body) or "phase" (the fast rung), see :mod:`flagella_gym.rungs`.
        actions: names from ``ACTION_NAMES``.
        control_interval: simulated time per step, τ, in (0, 50].
        sensors: number K of γ sensors along the flagellum, ≥ 1.
        observe_motors, observe_params: add n± / the applied action to the observation.
        max_time: episode length in τ (then truncated).
        params: base swimmer parameters (default: bull sperm, Sp = 1).
        activity_span, viscosity_span: factors of the log-scaled ranges (> 1), up to the
            rung's documented maxima (:mod:`flagella_gym.rungs.spans`; viscosity_span ≤ 8 on
            chemoEH, ≤ 2.5 on decoupled, whose beat ignores Sp; the phase rung's table says).
        max_curvature: |C| at action ±1 (> 0).
        points: arclength nodes of the solver (51 by default: beat R² > 0.999 against 201).
        integrator: "bdf" (compiled, default) or "ida" (SUNDIALS IDA); see SolverOptions.
        render_mode: None or "rgb_array".
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}
    #: the index of this env's one swimmer in its task's arrays
    _ONE = np.zeros(1, np.int64)

    def __init__(self, model: str = "chemoeh", actions: Sequence[str] = ("activity",),
                 control_interval: float = 0.5, sensors: int = 8, observe_motors: bool = False,
                 observe_params: bool = True, max_time: float = 100.0,
                 params: SwimmerParams | None = None, activity_span: float = 1.5,
                 viscosity_span: float = 2.0, max_curvature: float = 0.5, points: int = 51,
                 integrator: str = "bdf", render_mode: str | None = None):
        self._rung = get_rung(model)          # ValueError naming the valid models
        actions = tuple(actions)
        if not actions or any(a not in ACTION_NAMES for a in actions) or len(set(actions)) < len(actions):
            raise ValueError(f"actions must be distinct names from {ACTION_NAMES}, got {actions!r}")
        check_range("control_interval", control_interval, low=0.0, high=50.0, low_open=True)
        check_range("max_time", max_time, low=0.0, low_open=True)
        if not isinstance(sensors, int) or sensors < 1:
            raise ValueError(f"sensors must be an integer in [1, inf), got {sensors!r}")
        check_range("activity_span", activity_span, low=1.0, low_open=True)
        check_range("viscosity_span", viscosity_span, low=1.0, low_open=True)
        check_range("max_curvature", max_curvature, low=0.0, low_open=True)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.model = model
        self.action_names = actions
        self.control_interval = float(control_interval)
        self.sensors = sensors
        self.observe_motors = observe_motors
        self.observe_params = observe_params
        self.max_time = float(max_time)
        self.base_params = params or default_params()
        self.activity_span, self.viscosity_span = activity_span, viscosity_span
        self.max_curvature = max_curvature
        self.options = SolverOptions(points=points, integrator=integrator)
        self._rung.prepare(self.base_params, self.options, self._spans(), actions)
        check_interval = getattr(self._rung, "check_control_interval", None)
        if check_interval is not None:   # a rung whose steps are of fixed length
            check_interval(self.control_interval)
        self._check_action_box()
        self._task = self.make_task(1)
        self.render_mode = render_mode
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(actions),), np.float32)
        size = sensors * (3 if observe_motors else 1) + (len(actions) if observe_params else 0)
        size += self._task.extra_size
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (size,), np.float32)
        s = np.linspace(0.0, 1.0, points)
        self._sensor_index = np.rint(np.linspace(0, points - 1, sensors + 1)[1:]).astype(int)
        self._s = s
        self._sim: Swimmer | None = None
        self._action = np.zeros(len(actions))
        self._last_obs = np.zeros(size, np.float32)
        self._path: list[np.ndarray] = []
        self._advanced: str | None = None   # see set_advanced

    # -- the task (defined by subclasses, run here on this env's one swimmer) -----------
    def make_task(self, n: int) -> Task:
        """The env's task over ``n`` swimmers (:mod:`.task`); a vector env makes one for all
        its swimmers."""
        raise NotImplementedError

    def _reward(self, before: dict, after: dict) -> tuple[float, dict]:
        reward, terms = self._task.reward(self._ONE, before["head"][None], after["head"][None],
                                          np.array([self._sim.params.mu_a]),
                                          self.base_params.mu_a, self.control_interval)
        return float(reward[0]), {k: float(v[0]) for k, v in terms.items()}

    def _terminated(self, after: dict) -> bool:
        return bool(self._task.terminated(self._ONE, after["head"][None])[0])

    def _out_of_bounds(self, after: dict) -> bool:
        return bool(self._task.out_of_bounds(self._ONE, after["head"][None])[0])

    # -- physics helpers ---------------------------------------------------------------
    def _spans(self) -> tuple[float, float, float]:
        """(activity_span, viscosity_span, max_curvature): the reach of the actions."""
        return self.activity_span, self.viscosity_span, self.max_curvature

    def physical_params(self, action: np.ndarray, check: bool = False) -> SwimmerParams:
        """Swimmer parameters for a (clipped) action vector
        (:func:`~flagella_gym.parameters.physical_controls`);
        validated if ``check`` (the env checks the corners of its action box when it is made,
        and every action inside maps between them)."""
        mu_a, sp, curvature = physical_controls(
            np.asarray(action, float)[None], self.action_names, self.base_params,
            *self._spans())[0]
        values = {"activity": ("mu_a", float(mu_a)), "viscosity": ("sp", float(sp)),
                  "asymmetry": ("curvature", float(curvature))}
        changes = dict(values[name] for name in self.action_names)
        if check:
            return self.base_params.replace(**changes)
        return self.base_params.replace_checked(**changes)

    def _check_action_box(self) -> None:
        """Every corner of the action box gives valid parameters (ValueError naming the
        parameter otherwise); the map is monotone per action, so every action inside does."""
        k = len(self.action_names)
        for corner in range(2 ** k):
            self.physical_params(np.array([1.0 if corner >> j & 1 else -1.0
                                           for j in range(k)]), check=True)

    def head_state(self) -> dict:
        """Head centre (2,), heading (rad, direction the head points), time."""
        heads, heading = head_of(np.asarray(self._sim.pose, float)[None],
                                 self.base_params.head_major)
        return {"head": heads[0], "heading": heading[0], "time": self._sim.t}

    def swimmer_fields(self) -> dict[str, np.ndarray]:
        """The current state along the flagellum, arrays (m,): ``s``, lab centreline ``x``,
        ``y`` (L), ``gamma`` (rad, head frame), ``n_plus``, ``n_minus``."""
        f = self._sim.fields()
        return {"s": self._s, **{k: f[k] for k in ("x", "y", "gamma", "n_plus", "n_minus")}}

    @property
    def simulation(self) -> Swimmer | None:
        """The live swimmer of the current episode (a Simulation on the mechanistic rungs;
        None before the first reset); for inspection -- e.g. ``simulation.snapshot()``, which
        leaves the episode unchanged."""
        return self._sim

    def head_path(self) -> list[np.ndarray]:
        """Head centres (2,) at every step of the episode so far, L."""
        return list(self._path)

    def _observation(self, head: np.ndarray | None = None) -> np.ndarray:
        """The observation now; ``head`` (2,): the head centre if the caller has it."""
        f = self._sim.sensed(self._sensor_index)
        parts = [f["gamma"] / 2.0]
        if self.observe_motors:
            parts += [f["n_plus"], f["n_minus"]]
        if self.observe_params:
            parts.append(self._action)
        head = self.head_state()["head"] if head is None else head
        parts.append(self._task.extra_obs(self._ONE, head[None], [self.np_random])[0])
        obs = np.clip(np.concatenate(parts), -OBS_BOUND, OBS_BOUND).astype(np.float32)
        return obs

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # the same draws on every rung: one seed, one start, whatever the fidelity
        phase = int(self.np_random.integers(START_PHASES))
        heading = float(self.np_random.uniform(-math.pi, math.pi))
        self._sim = self._rung.start(self.base_params, self.options, self._spans(), phase,
                                     heading, self.action_names)
        self._advanced = None
        self._t0 = self._sim.t
        self._action = np.zeros(len(self.action_names))
        start = self.head_state()
        self._task.reset(self._ONE, start["head"][None], np.array([start["heading"]]),
                         [self.np_random])
        self._path = [start["head"]]
        self._last_obs = self._observation(start["head"])
        return self._last_obs.copy(), self._info(start, solver_failed=False)

    def step(self, action):
        """Apply ``action``, hold it for one control interval, then observe and reward.

        A step has three public phases: :meth:`begin_step` (apply the action),
        :meth:`advance_simulation` (integrate) and :meth:`finish_step` (observation, reward,
        episode end, info).  A batched driver (:mod:`.batched`) runs the first two for many
        envs at once and tells each env with :meth:`set_advanced`; its step then only finishes.
        """
        if self._advanced is not None:
            failure, self._advanced = self._advanced, None
        else:
            failure = self.begin_step(action) or self.advance_simulation()
        return self.finish_step(failure)

    def begin_step(self, action) -> str:
        """Phase 1: validate, clip and apply ``action``; returns a failure reason ('' if
        none)."""
        action = np.asarray(action, dtype=float).reshape(self.action_space.shape)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action!r}")
        action = np.clip(action, -1.0, 1.0)
        self._before = self.head_state()
        try:
            if not np.array_equal(action, self._action):
                self._sim.set_params(self.physical_params(action))
            self._action = action
        except (SolverFailure, RuntimeError) as exc:  # includes inconsistent restarts
            return str(exc)
        return ""

    def target_time(self) -> float:
        """Simulated time at the end of the step in progress, τ."""
        return self._sim.t + self.control_interval

    def advance_simulation(self) -> str:
        """Phase 2: hold the action for one control interval; returns a failure reason ('' if
        none)."""
        return self._sim.try_advance(self.target_time())

    def set_advanced(self, failure: str) -> None:
        """Phases 1 and 2 of the next step were done outside (by a batched driver), with
        ``failure`` ('' if none): the next :meth:`step` only finishes."""
        self._advanced = failure

    def finish_step(self, failure: str):
        """Phase 3: observation, reward, episode end and info after the simulation was
        advanced (or failed with reason ``failure``); the return value of :meth:`step`."""
        before = self._before
        if failure:
            info = self._info(before, solver_failed=True)
            info["failure_reason"] = failure
            return self._last_obs.copy(), 0.0, False, True, info
        after = self.head_state()
        self._path.append(after["head"])
        reward, terms = self._reward(before, after)
        obs = self._observation(after["head"])
        if not np.all(np.isfinite(obs)):  # never hand out NaN: end the episode instead
            info = self._info(after, solver_failed=True)
            info["failure_reason"] = "non-finite observation"
            return self._last_obs.copy(), 0.0, False, True, info
        self._last_obs = obs
        terminated = self._terminated(after)
        truncated = (not terminated) and (self._sim.t - self._t0 >= self.max_time - 1e-9
                                          or self._out_of_bounds(after))
        info = self._info(after, solver_failed=False)
        info["reward_terms"] = terms
        info["speed"] = float(planar_norm(after["head"] - before["head"])) / self.control_interval
        return obs.copy(), float(reward), bool(terminated), bool(truncated), info

    def _info(self, state: dict, solver_failed: bool) -> dict[str, Any]:
        params = self._sim.params
        return {"head_position": state["head"].copy(), "heading": state["heading"],
                "time": state["time"] - self._t0, "mu_a": params.mu_a, "sp": params.sp,
                "curvature": params.curvature, "solver_failed": solver_failed,
                # wall time left out: info must be reproducible for a given seed
                "solver": {k: v for k, v in self._sim.statistics().items()
                           if k != "wall_time_s"},
                **{k: (float(v[0]) if v.ndim == 1 else v[0])
                   for k, v in self._task.info(self._ONE, state["head"][None]).items()}}

    # -- pickling: the simulation travels as a snapshot (state, pose, step history) ------
    def __getstate__(self):
        state = self.__dict__.copy()
        if self._sim is not None:
            state["_sim"] = self._sim.snapshot()
        return state

    def __setstate__(self, state):
        sim = state["_sim"]
        self.__dict__.update(state)
        if sim is not None:
            self._sim = self._rung.restore(sim)

    # -- rendering ---------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from ..figures.env_frame import render_frame
        return render_frame(self)
