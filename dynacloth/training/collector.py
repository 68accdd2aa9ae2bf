"""Training episodes played in a child process, so that they run on one core while the learner updates on
another (DDPGConfig.overlap_collection).

A thread would share the interpreter with the learner: measured on DiagonalFold, an episode played by a
torch policy on a thread beside the updates took 1.45x as long as alone, one played by a NumPy policy
1.05x, so the two threads' torch calls contend. A process shares nothing but what it is sent.

The child is stateless between requests: each request carries the policy (actor and normaliser
weights), the episodes' reset seeds and the exploration generator's state, and each reply returns the
generator's state after the episodes. So the parent keeps owning everything a checkpoint stores, and
an episode played here is bit-identical to the same request played in the parent.
"""

from __future__ import annotations

import multiprocessing
import time
import traceback
from multiprocessing.connection import Connection
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from dynacloth.agents.agent import DDPGAgent, EnvDims
from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.episode import EpisodeBatch

PolicyArrays = dict[str, dict[str, np.ndarray]]
"""DDPGAgent.policy_state_dict() with every tensor as a NumPy array."""


def policy_arrays(agent: DDPGAgent) -> PolicyArrays:
    """The agent's acting weights as NumPy copies: cheap to send, and independent of later updates."""
    return {
        part: {name: tensor.detach().cpu().numpy().copy() for name, tensor in state.items()}
        for part, state in agent.policy_state_dict().items()
    }


class CollectorReply(NamedTuple):
    """What the child answers to one request."""

    episodes: EpisodeBatch
    diverged: list[int]
    """Indices of the episodes that diverged."""
    rng_state: dict[str, Any] | None
    """The exploration generator's state after the episodes (None for noise-free episodes)."""
    seconds: float
    """Wall seconds the child spent on the request."""
    cpu_seconds: float
    """CPU seconds the child's process used for it."""


class CollectorProcess:
    """A child process with n_envs envs of its own (default: config.n_rollout_envs), made from env_spec
    (the registered env with its make-time kwargs, without wrappers added later), that plays episodes on
    request, len(envs) at a time in lockstep (threads: one thread per env, else one after another):
    exploring ones, or noise-free ones for a test (DDPGConfig.overlap_test).

    One request is in flight at a time: submit(), then result()."""

    def __init__(
        self,
        env_spec: gym.envs.registration.EnvSpec,
        config: DDPGConfig,
        dims: EnvDims,
        n_envs: int | None = None,
        name: str = "dynacloth-collector",
        threads: bool = True,
    ) -> None:
        context = multiprocessing.get_context("spawn")  # fork is unsafe with torch's and MuJoCo's state
        self._connection, child = context.Pipe()
        n_envs = config.n_rollout_envs if n_envs is None else n_envs
        self._process = context.Process(
            target=_serve,
            args=(child, env_spec, config.to_dict(), tuple(dims), n_envs, threads),
            name=name,
            daemon=True,
        )
        self._process.start()
        child.close()
        self._pending = False
        self._ready = False

    def wait_ready(self) -> None:
        """Block until the child has imported its modules and made its envs (seconds, once)."""
        if not self._ready:
            self._receive()  # the child's first message says it is set up (or why it is not)
            self._ready = True

    def _receive(self) -> Any:
        try:
            kind, payload = self._connection.recv()
        except (EOFError, ConnectionResetError) as error:
            raise RuntimeError(f"the collector process died (exit code {self._process.exitcode})") from error
        if kind == "error":
            raise RuntimeError(f"the collector process failed:\n{payload}")
        return payload

    def submit(
        self, policy: PolicyArrays, seeds: list[int], rng_state: dict[str, Any] | None, horizon: int
    ) -> None:
        """Play one episode per seed, len(envs) at a time: exploring with a generator in rng_state, or
        noise-free (agent.act) with rng_state None."""
        if self._pending:
            raise RuntimeError("the collector already has a request in flight")
        self._connection.send((policy, [int(s) for s in seeds], rng_state, horizon))
        self._pending = True

    def ready(self) -> bool:
        """Whether result() would return without waiting (a request is in flight and answered). The
        child's first message only says it is set up: it is read here, and is no answer."""
        if not self._pending:
            return False
        if not self._ready:
            if not self._connection.poll():
                return False
            self.wait_ready()
        return self._connection.poll()

    def result(self) -> CollectorReply:
        if not self._pending:
            raise RuntimeError("the collector has no request in flight")
        self._pending = False
        self.wait_ready()
        arrays, diverged, rng_state, seconds, cpu_seconds = self._receive()
        return CollectorReply(EpisodeBatch(*arrays), diverged, rng_state, seconds, cpu_seconds)

    def close(self) -> None:
        if self._process.is_alive():
            try:
                self._connection.send(None)
            except (BrokenPipeError, EOFError, OSError):
                pass
            self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join()
        self._connection.close()


def _serve(
    connection: Connection,
    env_spec: gym.envs.registration.EnvSpec,
    config: dict[str, Any],
    dims: tuple,
    n_envs: int,
    threads: bool,
) -> None:
    """The child's loop: one reply per request until it receives None or the parent goes away (a parent
    killed mid-request, by a signal that runs no clean-up, leaves its collector to stop at the next group
    of episodes rather than play the rest of the request for nobody)."""
    import torch

    from dynacloth.replay.episode import concatenate_episodes
    from dynacloth.training.rollout import run_episodes

    try:
        agent_config = DDPGConfig.from_dict(config)
        torch.set_num_threads(1)
        agent = DDPGAgent(agent_config, EnvDims(*dims))
        envs = [gym.make(env_spec) for _ in range(n_envs)]
        setup_error = None
    except Exception:  # noqa: BLE001 - every request is answered with it, so the parent raises it
        envs, setup_error = [], traceback.format_exc()
    rng = np.random.default_rng()  # its state is replaced by each request's
    parent = multiprocessing.parent_process()
    connection.send(("ready", None) if setup_error is None else ("error", setup_error))
    try:
        while True:
            try:
                request = connection.recv()
            except EOFError:
                return
            if request is None:
                return
            if setup_error is not None:
                continue  # the parent has been told, and raises on reading it
            try:
                start, cpu_start = time.perf_counter(), time.process_time()
                policy, seeds, rng_state, horizon = request
                agent.load_policy_state_dict(
                    {part: {k: torch.from_numpy(v) for k, v in s.items()} for part, s in policy.items()}
                )
                if rng_state is None:
                    policy_fn = agent.act
                else:
                    rng.bit_generator.state = rng_state
                    policy_fn = lambda o, g: agent.explore(o, g, rng)  # noqa: E731
                diverged: list[int] = []
                batches = []
                for first in range(0, len(seeds), len(envs)):
                    if parent is not None and not parent.is_alive():
                        return  # a killed parent never reads the reply: stop within one group
                    cut: list[int] = []
                    group = seeds[first : first + len(envs)]
                    batches.append(
                        run_episodes(envs, policy_fn, group, horizon, diverged=cut, threads=threads)
                    )
                    diverged += [first + i for i in cut]
                episodes = concatenate_episodes(batches)
                seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu_start
                new_state = None if rng_state is None else rng.bit_generator.state
                reply = (tuple(episodes), diverged, new_state, seconds, cpu_seconds)
                connection.send(("ok", reply))
            except Exception:  # noqa: BLE001 - the parent re-raises it with this traceback
                connection.send(("error", traceback.format_exc()))
    finally:
        for env in envs:
            env.close()
