"""Deliberately broken variants of the code, and the test that must catch each.

Run ``.venv/bin/python tests/mutants.py [NAME ...]``: every mutation (or the named ones) is
applied in a fresh process before pytest collects its test, which must then fail; the script
prints CAUGHT or MISSED per mutation and exits 1 if any was missed.  (Not collected by pytest:
the file name does not start with ``test_``.)
"""

import subprocess
import sys
from pathlib import Path

import numpy as np


def ida_default_conv_fails():
    import flagella_gym.numerics.ida as m
    orig = m.IDA
    def IDA(*a, **k):
        k["max_conv_fails"] = 10
        return orig(*a, **k)
    m.IDA = IDA


def activity_span_halved():
    from flagella_gym.envs import base
    orig = base.SwimmerEnv.physical_params
    def pp(self, action):
        p = orig(self, action)
        return p.replace(mu_a=self.base_params.mu_a * self.activity_span ** (0.5 * float(action[0])))
    base.SwimmerEnv.physical_params = pp


def head_in_front_of_base():
    import math
    from flagella_gym.envs import base
    def head_state(self):
        x0, y0, th = self._sim.pose
        eps = self.base_params.head_major
        return {"head": np.array([x0 + eps * math.cos(th), y0 + eps * math.sin(th)]),
                "heading": th + math.pi, "time": self._sim.t}
    base.SwimmerEnv.head_state = head_state


def curvature_sign_flipped():
    from flagella_gym.envs import base
    orig = base.SwimmerEnv.physical_params
    def pp(self, action):
        p = orig(self, action)
        return p.replace(curvature=-p.curvature)
    base.SwimmerEnv.physical_params = pp


def snapshot_restarts():
    from flagella_gym import simulation
    orig = simulation.Simulation.snapshot
    def snap(self):
        self.restart()
        return orig(self)
    simulation.Simulation.snapshot = snap


def resume_skips_window():
    from flagella_gym.numerics import bdf
    def resume(self, history):
        self.state.assign(history.state)
        import copy
        self.stats = copy.deepcopy(history.stats)
        self.pending_status = history.pending_status
        self._ida_until = self._window_start = None
    bdf.BDFSolver.resume = resume


def element_threshold_off():
    from flagella_gym.physics import stability as st
    orig = st.critical_element_activity
    st.critical_element_activity = lambda *a, **k: 1.01 * orig(*a, **k)


def pi_squared_doubled():
    import math
    from flagella_gym.physics import stability as st
    st.critical_activity = lambda mu, eta, zeta, f_star=2.0: (2 * math.pi**2 + 4 * mu) / st._hopf_denominator(eta, zeta, f_star)


def frequency_formula_off():
    import math
    from flagella_gym.physics import stability as st
    def frequency(epsilon, eta, f_star=2.0):
        w02 = st.omega0_squared(eta, f_star)
        return math.sqrt(w02 * (1.0 + epsilon - 0.5 * w02 * epsilon ** 2) / (1.0 + epsilon) ** 2)
    st.frequency = frequency


def growth_factor_off():
    from flagella_gym.physics import stability as st
    st.growth_rate = lambda e, eta, f_star=2.0: e * st.omega0_squared(eta, f_star) / (1.0 + e)


def decoupling_without_mu():
    from flagella_gym.analysis import swimming
    from flagella_gym.analysis.summary import limit_cycle
    def ratio(ds, discard=0.5):
        n = limit_cycle(ds, "N", discard).values; g = limit_cycle(ds, "gamma", discard).values
        return float(np.std(n) / np.std(0.9 * float(ds.attrs["mu"]) * g))
    swimming.decoupling_ratio = ratio


def rotational_head_drag_doubled():
    from flagella_gym.physics import hydro, rigid_body
    orig = hydro.head_drag
    def head_drag(p):
        d = orig(p)
        return hydro.HeadDrag(d.tangential, d.normal, 2 * d.rotational)
    hydro.head_drag = head_drag
    rigid_body.head_drag = head_drag


def euler_pose():
    from flagella_gym.models import bodies
    from flagella_gym.physics import rigid_body
    orig = rigid_body.pose_step

    def pose_step(pose, before, after, dt):
        return orig(pose, before, before, dt)
    bodies.pose_step = pose_step


def no_cache():
    import tempfile, pathlib
    from flagella_gym.simulation import limit_cycle as lc
    lc.cache_dir = lambda: pathlib.Path(tempfile.mkdtemp())


def demo_without_policy():
    from flagella_gym import demo
    demo.SHIPPED_POLICY = "/nonexistent/model.zip"


def recording_unflipped():
    from flagella_gym.recording import layout
    layout.flip = lambda p: np.asarray(p, dtype=float)


def success_bonus_wide():
    from flagella_gym.envs import chemotaxis
    def term(self, idx, heads):
        return self.distance(idx, heads) < 2 * self.source_radius
    chemotaxis.ChemotaxisTask.terminated = term


def energy_per_step():
    from flagella_gym.envs import swim
    orig = swim.SwimEnv._reward
    def reward(self, before, after):
        r, terms = orig(self, before, after)
        e = -self.energy_cost * self._sim.params.mu_a / self.base_params.mu_a
        return terms["task"] + e, {**terms, "energy": e}
    swim.SwimEnv._reward = reward


def gaussian_width_distance():
    from flagella_gym.envs import chemotaxis
    orig = chemotaxis.ChemotaxisTask.reset
    def reset(self, idx, heads, headings, rngs):
        orig(self, idx, heads, headings, rngs)
        self.width[idx] *= 2
    chemotaxis.ChemotaxisTask.reset = reset


def refinement_stands_still():
    from flagella_gym.fitting import sweep_fit as fitting

    def refine(data, start, run, max_evaluations=30, log=lambda *_: None):
        best = {k: start[k] for k in ("mu", "mu_a", "eta", "zeta")}
        mode, omega = fitting._model_mode(fitting.MotorParams(**best), run)
        r2 = fitting.r_squared(data.on(np.linspace(0.0, 1.0, run.points)), mode)
        return {**best, "r2": r2, "mode": mode, "omega": omega}, r2, 1
    fitting.refine = refine


def csv_time_axis_off():
    from flagella_gym.analysis import waveforms
    orig = waveforms.load_waveform

    def load_waveform(path, *args, **kwargs):    # as if the CSV's times were read wrongly
        wave = orig(path, *args, **kwargs)
        if path.endswith(".csv"):
            return waveforms.Waveform(wave.psi, wave.s, 2.0 * wave.dt)
        return wave
    waveforms.load_waveform = load_waveform

def lost_episode_unflagged():
    from flagella_gym.agents import dask_vec_env as m
    orig = m.DaskVecEnv._lost_episode
    def lost(self, i, hung):
        obs, reward, done, info, reset_info = orig(self, i, hung)
        info.pop(m.WORKER_LOST)
        return obs, reward, done, info, reset_info
    m.DaskVecEnv._lost_episode = lost


def lost_episode_ends_at_the_new_start():
    from flagella_gym.agents import dask_vec_env as m
    orig = m.DaskVecEnv._lost_episode
    def lost(self, i, hung):
        obs, reward, done, info, reset_info = orig(self, i, hung)
        info["terminal_observation"] = obs   # the new env's first observation, not the last one
        return obs, reward, done, info, reset_info
    m.DaskVecEnv._lost_episode = lost


def evaluation_forgets_recurrent_state():
    from flagella_gym.agents import evaluation
    orig = evaluation.run_episode
    def run_episode(env, policy, seed, deterministic=True, on_step=None):
        class Forgetful:   # the policy's memory dropped before every step
            def __getattr__(self, name):
                return getattr(policy, name)
            def predict(self, obs, state=None, episode_start=None, deterministic=True):
                return policy.predict(obs, state=None, episode_start=episode_start,
                                      deterministic=deterministic)
        return orig(env, Forgetful(), seed, deterministic, on_step)
    evaluation.run_episode = run_episode


def mmrv_counts_swaps():
    from flagella_gym.agents import ranking
    def mmrv(reference, tested):   # the share of swapped pairs, blind to how far apart they are
        r, t = np.asarray(reference, float), np.asarray(tested, float)
        swapped = (t[:, None] < t[None, :]) != (r[:, None] < r[None, :])
        return float(swapped.any(axis=1).mean())
    ranking.mmrv = mmrv


def srcc_on_values():
    from flagella_gym.agents import ranking
    ranking.srcc = lambda reference, tested: float(np.corrcoef(reference, tested)[0, 1])


def wilson_as_normal():
    from flagella_gym.agents import ranking
    def interval(successes, n, z=1.96):
        p = successes / n
        half = z * np.sqrt(p * (1 - p) / n)
        return max(0.0, p - half), min(1.0, p + half)
    ranking.wilson_interval = interval


def recovery_ignores_before():
    from flagella_gym.agents import ranking
    original = ranking.recovered_fraction
    def share(source, before, after, resamples=10_000, seed=0):   # after / source: no baseline
        _, low, high = original(source, before, after, resamples, seed)
        return float(np.mean(after) / np.mean(source)), low, high
    ranking.recovered_fraction = share


def sampled_plays_the_mean():
    from flagella_gym.agents import evaluation
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.model.predict(observation, state=state, episode_start=episode_start,
                                  deterministic=True)
    evaluation.SampledActions.predict = predict


def surrogate_starts_at_snapshot_zero():
    from flagella_gym.surrogate import swimmers
    orig = swimmers.SurrogateSwimmers.reset
    def reset(self, mask, start, pose, controls=None):
        return orig(self, mask, np.zeros_like(np.asarray(start)), pose, controls)
    swimmers.SurrogateSwimmers.reset = reset


def surrogate_ignores_asymmetry():
    from flagella_gym.surrogate import swimmers
    orig = swimmers.SurrogateSwimmers.normalise
    def normalise(self, controls):
        u = orig(self, controls)
        u[:, 1] = 0.0
        return u
    swimmers.SurrogateSwimmers.normalise = normalise


def block_balance_drops_head_rotation():
    import inspect
    import numba
    from flagella_gym.physics import rigid_body
    source = inspect.getsource(rigid_body.balance_block.py_func)
    source = source[source.index("def "):].replace("+ head_rot", "+ 0.0")
    scope = dict(vars(rigid_body))
    exec(source, scope)
    rigid_body.balance_block = numba.njit(error_model="numpy")(scope["balance_block"])

#: mutation -> the test that must fail under it
MUTANTS = {
    "ida_default_conv_fails": "tests/test_envs.py::test_random_actions_at_the_bounds_stay_finite[decoupled-2000]",
    "activity_span_halved": "tests/test_envs.py::test_random_actions_at_the_bounds_stay_finite[decoupled-2000]",
    "head_in_front_of_base": "tests/test_envs.py::test_sensed_concentration_is_the_field_at_the_head",
    "curvature_sign_flipped": "tests/test_envs.py::test_fixed_asymmetry_swims_in_circles",
    "snapshot_restarts": "tests/test_envs.py::test_looking_at_an_env_mid_episode_changes_nothing[decoupled]",
    "resume_skips_window": "tests/test_integrator.py::test_snapshot_inside_an_ida_window_changes_nothing",
    "element_threshold_off": "tests/test_stability.py::test_element_threshold_against_its_linearised_ode",
    "pi_squared_doubled": "tests/test_stability.py::test_flagellum_threshold_growth_and_frequency_against_the_linearised_mode",
    "frequency_formula_off": "tests/test_stability.py::test_flagellum_threshold_growth_and_frequency_against_the_linearised_mode",
    "growth_factor_off": "tests/test_stability.py::test_flagellum_threshold_growth_and_frequency_against_the_linearised_mode",
    "decoupling_without_mu": "tests/test_swimmer.py::test_chemoeh_beat_equals_rd_in_the_decoupling_region",
    "rotational_head_drag_doubled": "tests/test_swimmer.py::test_static_curvature_turns_the_swimmer_at_the_rft_rate",
    "euler_pose": "tests/test_swimmer.py::test_static_curvature_turns_the_swimmer_at_the_rft_rate",
    "no_cache": "tests/test_limit_cycle.py::test_limit_cycle_is_periodic_and_cached",
    "demo_without_policy": "tests/test_recording.py::test_demo_writes_a_verified_recording_and_a_picture",
    "recording_unflipped": "tests/test_recording.py::test_recorded_episode_reads_back_with_the_env_values",
    "success_bonus_wide": "tests/test_env_tasks.py::test_point_source_progress_reward_and_success_bonus",
    "energy_per_step": "tests/test_env_tasks.py::test_energy_cost_charges_activity_per_interval",
    "gaussian_width_distance": "tests/test_env_tasks.py::test_gaussian_field_concentration_at_the_head",
    "refinement_stands_still": "tests/test_sweeps.py::test_fit_finds_the_grid_neighbours_of_an_off_grid_beat_and_refinement_moves_toward_it",
    "csv_time_axis_off": "tests/test_sweeps.py::test_csv_and_mat_waveforms_fit_like_the_npz",
    "evaluation_forgets_recurrent_state": "tests/test_agents.py::test_the_recurrent_policy_beats_the_feed_forward_one_under_sensing_noise",
    "lost_episode_unflagged": "tests/test_dask_vec_env.py::test_a_killed_worker_costs_its_episode_only_and_its_env_is_made_again",
    "mmrv_counts_swaps": "tests/test_policy_fidelity.py::test_mmrv_is_simplers_mean_maximum_rank_violation",
    "srcc_on_values": "tests/test_policy_fidelity.py::test_srcc_is_spearmans_rank_correlation",
    "wilson_as_normal": "tests/test_policy_fidelity.py::test_wilson_interval_matches_its_closed_form_and_stays_in_the_unit_interval",
    "sampled_plays_the_mean": "tests/test_agents.py::test_sampled_actions_are_the_policys_gaussian_draws_seeded_per_episode",
    "recovery_ignores_before": "tests/test_policy_fidelity.py::test_recovered_fraction_is_the_share_of_the_gap_with_a_bootstrap_interval",
    "lost_episode_ends_at_the_new_start": "tests/test_dask_vec_env.py::test_a_killed_worker_costs_its_episode_only_and_its_env_is_made_again",
    "surrogate_starts_at_snapshot_zero": "tests/test_surrogate.py::test_reset_starts_on_the_decoupled_rungs_snapshot_and_pose",
    "surrogate_ignores_asymmetry": "tests/test_surrogate.py::test_on_a_constant_control_the_surrogate_keeps_the_decoupled_cycle",
    "block_balance_drops_head_rotation": "tests/test_swimmer.py::test_the_block_balance_is_the_vectorised_balance_per_swimmer",
}


def _run(name: str, test: str) -> bool:
    """True if ``test`` fails an assertion with mutation ``name`` applied (not merely errors:
    a mutation that breaks the test's machinery proves nothing)."""
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import mutants; "
            f"mutants.{name}(); import pytest; "
            f"sys.exit(pytest.main(['-q', '-x', '-p', 'no:cacheprovider', {test!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=Path(__file__).parents[1])
    failed_an_assertion = "AssertionError" in proc.stdout or "\nE       assert" in proc.stdout
    return proc.returncode == 1 and failed_an_assertion


if __name__ == "__main__":
    names = sys.argv[1:] or list(MUTANTS)
    missed = []
    for name in names:
        caught = _run(name, MUTANTS[name])
        print(f"{'CAUGHT' if caught else 'MISSED'}  {name:30s} {MUTANTS[name]}", flush=True)
        missed += [] if caught else [name]
    sys.exit(1 if missed else 0)
