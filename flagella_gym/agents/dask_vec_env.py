"""An SB3 ``VecEnv`` whose sub-envs live on the workers of a Dask cluster.

``SubprocVecEnv`` stops at one host.  :class:`DaskVecEnv` puts each sub-env in a Dask actor
(:class:`EnvHost`) on a worker of any Dask cluster -- the embedded local one, a scheduler by
address, or workers started on SLURM with dask-jobqueue, as the sweeps are deployed -- and
speaks SB3's ``VecEnv`` API, so PPO and SAC train on it unmodified::

    with client_for(scheduler=None, workers=2) as client:
        venv = DaskVecEnv([make_env_0, make_env_1], client)
        PPO("MlpPolicy", VecMonitor(venv)).learn(100_000)

Dask, not Ray, because the project already deploys Dask (sweeps, phase tables) and one
engine means one cluster recipe; its actors are exactly a stateful object on a named worker.

Faults.  A sub-env's step that does not come back -- its worker died (an error on the call)
or hangs (no answer within ``step_timeout_s``) -- costs that episode only: the step returns
``done`` with ``infos[i]["worker_lost"] = True`` and ``TimeLimit.truncated = True`` (so PPO
bootstraps from the last observation, ``terminal_observation``, instead of scoring the cut
as an end), and the env is made again from its factory on another worker (a hung worker is
restarted first, so it stops holding a core).  The other sub-envs go on unaffected.

Results equal ``SubprocVecEnv``'s for the same factories, seeds and actions (the same
auto-reset and ``terminal_observation`` conventions): a test holds them to each other.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["DaskVecEnv", "EnvHost", "WORKER_LOST"]

#: the info key that marks an episode cut short by a lost or hung worker
WORKER_LOST = "worker_lost"

#: how long a hung worker's nanny may try to close it before killing it, s
RESTART_TIMEOUT_S = 20.0

# The hosts of one worker process take turns: a worker with n threads computes n envs at a
# time, as Dask promises for its tasks (the serve threads would otherwise share the cores).
_WORKER_SLOTS: dict[int, Any] = {}


def _worker_slots(nthreads: int):
    import threading
    return _WORKER_SLOTS.setdefault(nthreads, threading.BoundedSemaphore(nthreads))


class EnvHost:
    """One sub-env on a Dask worker: a Dask actor that serves SubprocVecEnv's command loop.

    Dask places the host on a worker, keeps it alive while the VecEnv holds its future and
    tells when its worker is gone; the steps themselves go over a direct authenticated
    connection (``multiprocessing.connection``, pickled tuples) served by a thread of the
    worker, because a round trip through the client's and the worker's event loops costs
    milliseconds per step (docs/training.md).

    Args:
        make_env: a picklable callable returning the env (called on the worker).
        authkey: the connection's shared secret (bytes).
    """

    def __init__(self, make_env: Callable[[], gym.Env], authkey: bytes):
        import threading
        from multiprocessing.connection import Listener
        from urllib.parse import urlparse

        from distributed import get_worker
        from stable_baselines3.common.vec_env.patch_gym import _patch_env
        os.environ["OMP_NUM_THREADS"] = "1"   # one BLAS thread: the solvers are serial
        self.env = _patch_env(make_env())
        worker = get_worker()
        self._slots = _worker_slots(max(1, int(worker.state.nthreads)))
        host = urlparse(worker.address).hostname
        self._listener = Listener((host, 0), authkey=authkey)
        self._thread = threading.Thread(target=self._serve, daemon=True,
                                        name="flagella-gym-env-host")
        self._thread.start()

    def endpoint(self) -> tuple[str, int]:
        """(host, port) of the connection to step this env through."""
        return self._listener.address

    def _serve(self) -> None:
        with self._listener.accept() as conn:
            self._listener.close()
            while True:
                try:
                    command, args = conn.recv()
                except (EOFError, OSError):
                    break
                with self._slots:
                    start = time.perf_counter()
                    try:
                        reply = ("ok", getattr(self, command)(*args))
                    except Exception as error:   # noqa: BLE001  (raised again in the VecEnv)
                        reply = ("error", error)
                    reply += (time.perf_counter() - start,)
                conn.send(reply)
                if command == "close":
                    break

    # -- the commands (SubprocVecEnv's) ------------------------------------------------
    def reset(self, seed: int | None, options: dict) -> tuple[Any, dict]:
        return self.env.reset(seed=seed, **({"options": options} if options else {}))

    def step(self, action) -> tuple[Any, float, bool, dict, dict]:
        """(obs, reward, done, info, reset_info); on done the env is reset at once and
        ``info["terminal_observation"]`` holds the episode's last observation."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        done = bool(terminated or truncated)
        info["TimeLimit.truncated"] = bool(truncated and not terminated)
        reset_info: dict = {}
        if done:
            info["terminal_observation"] = obs
            obs, reset_info = self.env.reset()
        return obs, reward, done, info, reset_info

    def spaces(self) -> tuple[gym.Space, gym.Space]:
        return self.env.observation_space, self.env.action_space

    def call(self, name: str, args: tuple, kwargs: dict) -> Any:
        return self.env.get_wrapper_attr(name)(*args, **kwargs)

    def get_attr(self, name: str) -> Any:
        return self.env.get_wrapper_attr(name)

    def has_attr(self, name: str) -> bool:
        try:
            self.env.get_wrapper_attr(name)
            return True
        except AttributeError:
            return False

    def set_attr(self, name: str, value: Any) -> None:
        setattr(self.env, name, value)

    def is_wrapped(self, wrapper_class: type) -> bool:
        from stable_baselines3.common.env_util import is_wrapped
        return is_wrapped(self.env, wrapper_class)

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()


class _Lost(Exception):
    """A host that did not answer: its worker is gone (``hung`` False) or timed out."""

    def __init__(self, hung: bool):
        super().__init__("hung" if hung else "lost")
        self.hung = hung


class _Connection:
    """The VecEnv's end of one host's connection: send a command, wait for its reply."""

    def __init__(self, endpoint: tuple[str, int], authkey: bytes):
        from multiprocessing.connection import Client
        self.conn = Client(tuple(endpoint), authkey=authkey)
        self.broken = False
        self.stepped = False     # the first step loads compiled kernels: start_timeout_s
        self.compute_s = 0.0     # the host's time on the last command, s

    def send(self, command: str, *args) -> None:
        try:
            self.conn.send((command, args))
        except OSError:
            self.broken = True

    def recv(self, timeout_s: float) -> Any:
        """The reply, or :class:`_Lost`; an exception the env raised is raised here."""
        if self.broken:
            raise _Lost(hung=False)
        try:
            if not self.conn.poll(max(0.0, timeout_s)):
                raise _Lost(hung=True)
            status, value, self.compute_s = self.conn.recv()
        except (EOFError, OSError):
            raise _Lost(hung=False) from None
        if status == "error":
            raise value
        return value

    def call(self, timeout_s: float, command: str, *args) -> Any:
        self.send(command, *args)
        return self.recv(timeout_s)

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass


class DaskVecEnv(VecEnv):
    """``env_fns`` as sub-envs on the workers of ``client``'s cluster, as an SB3 VecEnv.

    Args:
        env_fns: one picklable factory per sub-env (as for ``SubprocVecEnv``).
        client: a ``distributed.Client``; sub-env ``i`` goes to worker ``i mod n_workers``
            (workers sorted by address), so with as many workers as envs each has its own.
        step_timeout_s: seconds a step (or reset) may take before its worker counts as hung
            (s, > 0; set it well above the slowest control interval's solve).
        start_timeout_s: the same for making an env on a worker and for its first step (s,
            > 0: a fresh worker imports the package and loads compiled kernels first).
        keep_step_times: record every step's compute time on each host
            (:meth:`compute_times`; for benchmarks: 8 bytes per env and step).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], client,
                 step_timeout_s: float = 300.0, start_timeout_s: float = 300.0,
                 keep_step_times: bool = False):
        if not env_fns:
            raise ValueError("env_fns must hold at least one env factory, got none")
        for name, value in (("step_timeout_s", step_timeout_s),
                            ("start_timeout_s", start_timeout_s)):
            if not value > 0:
                raise ValueError(f"{name} must be in (0, inf) s, got {value!r}")
        self.client = client
        self.env_fns = list(env_fns)
        self.step_timeout_s = float(step_timeout_s)
        self.start_timeout_s = float(start_timeout_s)
        self.n_lost = 0                      # episodes cut short by lost or hung workers
        self.keep_step_times = keep_step_times
        self._step_times: list[list[float]] = []
        n = len(self.env_fns)
        self._authkey = os.urandom(16)
        self._generation = [0] * n
        self._recovery_seed = 0
        self._futures: list[Any] = [None] * n
        self._connections: list[_Connection] = [None] * n   # type: ignore[list-item]
        self._host_workers: list[str] = [""] * n
        self._last_obs: list[Any] = [None] * n
        self.closed = False
        workers = self._live_workers()
        futures = [self._submit_host(i, workers[i % len(workers)]) for i in range(n)]
        for i, future in enumerate(futures):   # made on all workers at once
            self._connect(i, future)
        observation_space, action_space = self._connections[0].call(self.start_timeout_s,
                                                                    "spaces")
        super().__init__(n, observation_space, action_space)

    # -- placement ----------------------------------------------------------------------
    def _live_workers(self, avoid: str | None = None) -> list[str]:
        """Addresses of the live workers but ``avoid`` (sorted); waits for one when there is
        none yet (a nanny restarting the only worker: it comes back at a new address)."""
        start = time.monotonic()
        while True:
            workers = sorted(self.client.scheduler_info(n_workers=-1)["workers"])
            others = [w for w in workers if w != avoid]
            if others:
                return others
            if time.monotonic() - start > self.start_timeout_s:
                raise RuntimeError("DaskVecEnv: no Dask worker to host an env on within "
                                   f"start_timeout_s = {self.start_timeout_s} s")
            time.sleep(0.2)

    def _submit_host(self, i: int, worker: str):
        """Start making env ``i`` on ``worker``; returns the actor's future."""
        key = f"flagella-gym-env-{i}-{self._generation[i]}-{id(self):x}"
        self._host_workers[i] = worker
        return self.client.submit(EnvHost, self.env_fns[i], self._authkey, actor=True,
                                  workers=[worker], allow_other_workers=False, key=key,
                                  pure=False)

    def _connect(self, i: int, future) -> None:
        """Wait for env ``i``'s host and open its connection."""
        host = future.result(timeout=self.start_timeout_s)
        endpoint = host.endpoint().result(self.start_timeout_s)
        self._futures[i] = future
        self._connections[i] = _Connection(endpoint, self._authkey)

    def _restart_worker(self, worker: str) -> None:
        """Have ``worker``'s nanny restart it, waiting at most :data:`RESTART_TIMEOUT_S` (+ a
        margin) whatever happens.  The nanny first asks the worker to close, for as long as the
        timeout it is given, and a worker whose env thread sleeps may not close: with
        start_timeout_s (300 s) as that timeout, one restart outlived a 240 s test.  If the
        restart does not return in time, the env is made on another worker regardless."""
        def restart() -> None:
            try:
                self.client.restart_workers([worker], timeout=RESTART_TIMEOUT_S)
            except Exception:   # noqa: BLE001  (already gone, or a worker without a nanny)
                pass
        thread = threading.Thread(target=restart, name="DaskVecEnv-restart", daemon=True)
        thread.start()
        thread.join(RESTART_TIMEOUT_S + 10.0)

    def _replace_host(self, i: int, hung: bool) -> tuple[Any, dict]:
        """Make env ``i`` again on another worker (restarting its old one if it hung) and
        reset it; returns the new env's first observation and reset info."""
        old = self._host_workers[i]
        self._connections[i].close()
        if hung:   # a hung env holds a core: the worker's nanny kills and restarts it
            self._restart_worker(old)
        self._futures[i].release()
        self._generation[i] += 1
        load = {w: self._host_workers.count(w) for w in self._live_workers(avoid=old)}
        self._connect(i, self._submit_host(i, min(load, key=lambda w: (load[w], w))))
        # a new episode seed, so the restarted env does not replay its first episode
        seed = int(np.random.SeedSequence([self._recovery_seed, i, self._generation[i]])
                   .generate_state(1)[0])
        return self._connections[i].call(self.start_timeout_s, "reset", seed, {})

    # -- the VecEnv API -------------------------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        self._recovery_seed = 0 if seed is None else int(seed)
        return super().seed(seed)

    def reset(self):
        for i, connection in enumerate(self._connections):
            connection.send("reset", self._seeds[i], self._options[i])
        results = []
        for i, connection in enumerate(self._connections):
            try:
                results.append(connection.recv(self.step_timeout_s))
            except _Lost as lost:
                self.n_lost += 1
                obs, reset_info = self._replace_host(i, lost.hung)
                results.append((obs, {**reset_info, WORKER_LOST: True}))
        obs, reset_infos = zip(*results)
        self.reset_infos = list(reset_infos)
        self._last_obs = list(obs)
        self._reset_seeds()
        self._reset_options()
        return _stack(obs)

    def step_async(self, actions: np.ndarray) -> None:
        for connection, action in zip(self._connections, np.asarray(actions)):
            connection.send("step", action)

    def step_wait(self):
        start = time.monotonic()
        results = []
        for i, connection in enumerate(self._connections):
            timeout = self.step_timeout_s if connection.stepped else self.start_timeout_s
            try:
                results.append(connection.recv(start + timeout - time.monotonic()))
                connection.stepped = True
            except _Lost as lost:
                results.append(self._lost_episode(i, lost.hung))
        obs, rewards, dones, infos, reset_infos = zip(*results)
        self.reset_infos = list(reset_infos)
        self._last_obs = list(obs)
        if self.keep_step_times:
            self._step_times.append([c.compute_s for c in self._connections])
        return _stack(obs), np.stack(rewards), np.stack(dones), list(infos)

    def compute_times(self) -> np.ndarray:
        """Each step's compute time on each host (steps × envs, s; ``keep_step_times``)."""
        return np.asarray(self._step_times, dtype=float).reshape(-1, self.num_envs)

    def _lost_episode(self, i: int, hung: bool) -> tuple[Any, float, bool, dict, dict]:
        """Env ``i``'s step when its worker was lost: a truncated end at the last observation,
        then the first observation of the env made again elsewhere."""
        self.n_lost += 1
        lost_on = self._host_workers[i]
        obs, reset_info = self._replace_host(i, hung)
        info = {WORKER_LOST: True, "TimeLimit.truncated": True, "lost_worker": lost_on,
                "worker_hung": hung, "terminal_observation": self._last_obs[i]}
        return obs, 0.0, True, info, reset_info

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for connection in self._connections:
            connection.send("close")
        for i, connection in enumerate(self._connections):
            try:
                connection.recv(min(self.step_timeout_s, 30.0))
            except Exception:   # noqa: BLE001  (its worker is gone: nothing to close)
                pass
            connection.close()
            self._futures[i].release()

    # -- per-env access ---------------------------------------------------------------------
    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def _call(self, command: str, *args, indices=None) -> list[Any]:
        chosen = self._indices(indices)
        for i in chosen:
            self._connections[i].send(command, *args)
        return [self._connections[i].recv(self.step_timeout_s) for i in chosen]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return self._call("get_attr", attr_name, indices=indices)

    def has_attr(self, attr_name: str) -> bool:
        return all(self._call("has_attr", attr_name))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        self._call("set_attr", attr_name, value, indices=indices)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return self._call("call", method_name, method_args, method_kwargs, indices=indices)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return self._call("is_wrapped", wrapper_class, indices=indices)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return self._call("render")

    @property
    def host_workers(self) -> list[str]:
        """The worker address each sub-env lives on."""
        return list(self._host_workers)


def _stack(obs: Sequence[Any]) -> np.ndarray:
    return np.stack([np.asarray(o) for o in obs])
