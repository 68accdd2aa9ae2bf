"""The epoch / cycle schedule: collect episodes, train on HER batches (+ demo rows), move targets, test."""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from dynacloth.agents.agent import DDPGAgent, UpdateStats
from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.buffer import EpisodeReplayBuffer
from dynacloth.replay.episode import EpisodeBatch, concatenate_episodes
from dynacloth.replay.her import RewardFn, TransitionBatch, concatenate_transitions, sample_her_transitions
from dynacloth.training.collector import CollectorProcess, policy_arrays
from dynacloth.training.logger import PROGRESS_COLUMNS
from dynacloth.training.rollout import (
    EXPLORE_STREAM,
    TEST_STREAM,
    TRAIN_STREAM,
    episode_seed,
    run_episodes,
    run_vector_episodes,
)

BUSY_PARTS = ("collect", "learn")
TEST_COLUMNS = ("test/success_rate", "test/mean_q", "time/test_s", "time/cpu_s")
"""What a test adds to its epoch's row (time/cpu_s: added to the training's)."""


@dataclass
class Trainer:
    """One run's moving parts. Every random draw comes from `rngs` or from an episode's reset seed,
    which is derived from (config.seed, episode index); so epoch e's work depends only on the state
    at the start of epoch e, which is what a checkpoint stores."""

    config: DDPGConfig
    envs: Sequence[gym.Env]
    horizon: int
    reward_fn: RewardFn
    agent: DDPGAgent
    buffer: EpisodeReplayBuffer
    demo_buffer: EpisodeReplayBuffer | None
    rngs: dict[str, np.random.Generator]
    """Generators by use: action noise ("explore") and replay sampling ("sample")."""
    collectors: list[CollectorProcess] = field(default_factory=list)
    """The n_collectors child processes that play training episodes with overlap_collection; started by
    the first overlapped epoch, stopped by close()."""
    busy_seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(BUSY_PARTS, 0.0))
    """Seconds spent so far this epoch collecting (playing and storing) and learning (a test times itself:
    test_here, finish_test); with overlap_collection, collecting and learning overlap, so their sum
    can exceed the epoch's time."""
    collector_cpu_seconds: float = 0.0
    """CPU seconds the collector processes used so far this epoch."""
    rollout_vector: gym.vector.VectorEnv | None = None
    """With backend='warp': the vector env whose n_rollout_envs worlds play the training episodes."""
    test_vector: gym.vector.VectorEnv | None = None
    """With backend='warp': the vector env whose worlds play the test episodes, as many at a time."""
    tester: CollectorProcess | None = None
    """The child process that plays test episodes with overlap_test; started by the first submit_test(),
    stopped by close()."""
    tested_agent: DDPGAgent | None = None
    """With overlap_test: the copy of the agent (policy and critic) that the test in flight plays and
    scores; the learner's agent moves on meanwhile."""

    def _child_spec(self) -> gym.envs.registration.EnvSpec:
        spec = self.envs[0].spec
        if spec is None:
            raise ValueError("overlap_collection and overlap_test need envs made by gym.make (with a spec)")
        # The registered env with its make-time kwargs; wrappers added after make are not remade.
        return dataclasses.replace(spec, additional_wrappers=())

    def start_collectors(self) -> list[CollectorProcess]:
        """The collector processes, started on first use (their set-up then overlaps the first updates)."""
        while len(self.collectors) < self.config.n_collectors:
            name = f"dynacloth-collector-{len(self.collectors)}"
            self.collectors.append(
                CollectorProcess(self._child_spec(), self.config, self.agent.dims, name=name)
            )
        return self.collectors

    def close(self) -> None:
        """Stop the collector and tester processes, if they were started."""
        for child in [*self.collectors, self.tester]:
            if child is not None:
                child.close()
        self.collectors, self.tester = [], None

    def update_normalisers(self, episodes: EpisodeBatch) -> None:
        """Update obs/goal statistics from HER-relabelled transitions of episodes (as they are sampled)."""
        n = episodes.n_episodes * episodes.horizon
        batch = sample_her_transitions(episodes, n, self.config.future_p, self.reward_fn, self.rngs["sample"])
        self.agent.update_normalisers(batch.obs, batch.goal)

    def episode_seeds(self, first_episode: int) -> list[int]:
        """Reset seeds of the training episodes first_episode, first_episode + 1, ... of one cycle."""
        n = self.config.n_rollout_envs
        return [episode_seed(self.config.seed, TRAIN_STREAM, first_episode + i) for i in range(n)]

    def cycle_noise(self, cycle: int) -> np.random.Generator:
        """With n_collectors > 1: the exploration generator of cycle `cycle` of the run (0-based, counted
        over epochs), a pure function of (seed, cycle); else the run's one "explore" generator."""
        if self.config.n_collectors == 1:
            return self.rngs["explore"]
        return np.random.default_rng(episode_seed(self.config.seed, EXPLORE_STREAM, cycle))

    def play(
        self, first_episode: int, rng: np.random.Generator | None = None
    ) -> tuple[EpisodeBatch, list[int]]:
        """One cycle's exploring episodes of the current policy, with noise from rng (default: the
        "explore" generator), and the indices of those that diverged."""
        start = time.perf_counter()
        rng = self.rngs["explore"] if rng is None else rng
        diverged: list[int] = []

        def policy(observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
            return self.agent.explore(observation, goal, rng)

        seeds = self.episode_seeds(first_episode)
        if self.rollout_vector is not None:
            episodes = run_vector_episodes(
                self.rollout_vector, policy, seeds, self.horizon, diverged=diverged
            )
        else:
            episodes = run_episodes(self.envs, policy, seeds, self.horizon, diverged=diverged)
        self.busy_seconds["collect"] += time.perf_counter() - start
        return episodes, diverged

    def store(self, episodes: EpisodeBatch, diverged: list[int]) -> None:
        """Episodes that did not diverge go into the replay buffer and the normalisers."""
        start = time.perf_counter()
        kept = [i for i in range(episodes.n_episodes) if i not in diverged]
        if kept:
            stored = EpisodeBatch(*(array[kept] for array in episodes))
            self.buffer.store(stored)
            self.update_normalisers(stored)
        self.busy_seconds["collect"] += time.perf_counter() - start

    def collect(self, first_episode: int, rng: np.random.Generator | None = None) -> EpisodeBatch:
        """play() with the current policy, then store(); returns every episode played."""
        episodes, diverged = self.play(first_episode, rng)
        self.store(episodes, diverged)
        return episodes

    def sample_batch(self) -> tuple[TransitionBatch, int]:
        """agent_batch_size agent rows, then demo_batch_size demo rows when demos are on."""
        c, rng = self.config, self.rngs["sample"]
        returns = (c.n_step, c.gamma)
        batch = self.buffer.sample(c.agent_batch_size, c.future_p, self.reward_fn, rng, *returns)
        if self.demo_buffer is None:
            return batch, 0
        demos = self.demo_buffer.sample(c.demo_batch_size, c.future_p, self.reward_fn, rng, *returns)
        return concatenate_transitions(batch, demos), c.demo_batch_size

    def learn(self) -> list[UpdateStats]:
        """n_batches gradient steps, then one target-network move."""
        start = time.perf_counter()
        stats = [self.agent.train_step(*self.sample_batch()) for _ in range(self.config.n_batches)]
        self.agent.update_targets()
        self.busy_seconds["learn"] += time.perf_counter() - start
        return stats

    def test_seeds(self, epoch: int) -> list[int]:
        """Reset seeds of epoch `epoch`'s test episodes."""
        first = epoch * self.config.n_test_rollouts
        indices = range(first, first + self.config.n_test_rollouts)
        return [episode_seed(self.config.seed, TEST_STREAM, i) for i in indices]

    def test(self, epoch: int) -> EpisodeBatch:
        """Epoch `epoch`'s n_test_rollouts noise-free episodes, here, in groups of at most n_test_envs
        (and len(envs))."""
        seeds = self.test_seeds(epoch)
        if self.test_vector is not None:
            width = self.test_vector.num_envs
            groups = [seeds[i : i + width] for i in range(0, len(seeds), width)]
            batches = [
                run_vector_episodes(self.test_vector, self.agent.act, group, self.horizon) for group in groups
            ]
        else:
            width = min(len(self.envs), self.config.n_test_envs)
            groups = [seeds[i : i + width] for i in range(0, len(seeds), width)]
            batches = [run_episodes(self.envs, self.agent.act, group, self.horizon) for group in groups]
        return concatenate_episodes(batches)

    def run_cycles(
        self, epoch: int, on_cycle: Callable[[int], None] | None
    ) -> tuple[list[np.ndarray], list[UpdateStats]]:
        """The epoch's n_cycles of collecting and learning; (final success of each cycle's episodes,
        every update's stats). With overlap_collection, cycle c + k's episodes (k = n_collectors) are
        played by collector process (c + k) mod k during cycle c's updates, and the epoch's first k
        cycles at once, cycle 0 here (see DDPGConfig.overlap_collection and n_collectors)."""
        c = self.config

        def first_episode(cycle: int) -> int:
            return (epoch * c.n_cycles + cycle) * c.n_rollout_envs

        def noise(cycle: int) -> np.random.Generator:
            return self.cycle_noise(epoch * c.n_cycles + cycle)

        train_success: list[np.ndarray] = []
        stats: list[UpdateStats] = []
        if not c.overlap_collection or c.n_cycles == 1:  # one cycle has nothing to overlap
            for cycle in range(c.n_cycles):
                train_success.append(self.collect(first_episode(cycle), noise(cycle)).is_success[:, -1])
                stats += self.learn()
                if on_cycle is not None:
                    on_cycle(cycle)
            return train_success, stats
        collectors = self.start_collectors()
        k = len(collectors)
        # The n_collectors == 1 noise generator passes from cycle to cycle, so it is read at submission
        # and written back from the reply, in cycle order; with more, each cycle has its own.
        shared_noise = k == 1

        def submit(cycle: int) -> None:
            # The copy of the policy is taken when this is called: a fixed point of the schedule.
            state = noise(cycle).bit_generator.state
            seeds = self.episode_seeds(first_episode(cycle))
            collectors[cycle % k].submit(policy_arrays(self.agent), seeds, state, self.horizon)

        for cycle in range(1, min(k, c.n_cycles)):
            submit(cycle)
        episodes = self.collect(first_episode(0), noise(0))
        for cycle in range(c.n_cycles):
            train_success.append(episodes.is_success[:, -1])
            if cycle + k < c.n_cycles:
                # After cycle c's episodes were stored and before its updates.
                submit(cycle + k)
            stats += self.learn()
            if cycle + 1 < c.n_cycles:
                reply = collectors[(cycle + 1) % k].result()
                self.busy_seconds["collect"] += reply.seconds
                self.collector_cpu_seconds += reply.cpu_seconds
                if shared_noise:
                    self.rngs["explore"].bit_generator.state = reply.rng_state
                episodes = reply.episodes
                self.store(episodes, reply.diverged)
            if on_cycle is not None:
                on_cycle(cycle)
        return train_success, stats

    def test_here(self, epoch: int) -> dict[str, float]:
        """Epoch `epoch`'s test, played now by the current agent: its TEST_COLUMNS."""
        start, cpu_start = time.perf_counter(), time.process_time()
        tested = self.test(epoch)
        fields = _test_scores(tested, self.agent)
        return {
            **fields,
            "time/test_s": time.perf_counter() - start,
            "time/cpu_s": time.process_time() - cpu_start,
        }

    def submit_test(self, epoch: int) -> None:
        """Start epoch `epoch`'s test in the tester process (overlap_test), played by a copy of the agent
        as it is now; finish_test() waits for it."""
        if self.tester is None:
            # As wide as test() plays (a batch's width changes the policy's rounding), on one core.
            width = min(len(self.envs), self.config.n_test_envs)
            self.tester = CollectorProcess(
                self._child_spec(), self.config, self.agent.dims, width, "dynacloth-tester", threads=False
            )
        if self.tested_agent is None:
            self.tested_agent = copy.deepcopy(self.agent)  # a copy draws no random numbers
        self.tested_agent.load_policy_state_dict(self.agent.policy_state_dict())
        self.tested_agent.critic.load_state_dict(self.agent.critic.state_dict())
        self.tester.submit(policy_arrays(self.tested_agent), self.test_seeds(epoch), None, self.horizon)

    def test_ready(self) -> bool:
        """Whether a submitted test has finished (finish_test() would not wait)."""
        return self.tester is not None and self.tester.ready()

    def finish_test(self) -> tuple[dict[str, float], DDPGAgent]:
        """Wait for the submitted test: its TEST_COLUMNS, and the agent copy that played it."""
        if self.tester is None or self.tested_agent is None:
            raise RuntimeError("no test was submitted")
        reply = self.tester.result()
        fields = _test_scores(reply.episodes, self.tested_agent)
        return {**fields, "time/test_s": reply.seconds, "time/cpu_s": reply.cpu_seconds}, self.tested_agent

    def run_epoch(self, epoch: int, on_cycle: Callable[[int], None] | None = None) -> dict[str, float]:
        """Epoch `epoch`'s training, then its test here: its whole progress.csv row."""
        return epoch_row(self.train_epoch(epoch, on_cycle), self.test_here(epoch), test_overlapped=False)

    def train_epoch(self, epoch: int, on_cycle: Callable[[int], None] | None = None) -> dict[str, float]:
        """Epoch `epoch` (0-based) of the schedule without its test; returns its progress.csv row but
        for TEST_COLUMNS (time/cpu_s: the training's alone).

        on_cycle(cycle) is called after each cycle (0-based) has collected its episodes and learnt; it
        cannot change what is learnt (a progress bar, or finishing an earlier epoch's test)."""
        c = self.config
        start, cpu_start = time.perf_counter(), time.process_time()
        self.busy_seconds = dict.fromkeys(self.busy_seconds, 0.0)
        self.collector_cpu_seconds = 0.0
        train_success, stats = self.run_cycles(epoch, on_cycle)
        episodes_done = (epoch + 1) * c.n_cycles * c.n_rollout_envs
        return {
            "epoch": epoch,
            "train/success_rate": float(np.concatenate(train_success).mean(dtype=np.float64)),
            "train/mean_q": _mean(s.mean_q for s in stats),
            "losses/actor": _mean(s.actor_loss for s in stats),
            "losses/critic": _mean(s.critic_loss for s in stats),
            "losses/bc": _mean(s.bc_loss for s in stats),
            "losses/q_filter_pass_rate": _mean(s.q_filter_pass_rate for s in stats),
            "time/epoch_s": time.perf_counter() - start,
            "time/collect_s": self.busy_seconds["collect"],
            "time/learn_s": self.busy_seconds["learn"],
            "time/cpu_s": time.process_time() - cpu_start + self.collector_cpu_seconds,
            "total/env_steps": episodes_done * self.horizon,
            "total/episodes": episodes_done,
        }


def epoch_row(training: dict[str, float], test: dict[str, float], test_overlapped: bool) -> dict[str, float]:
    """An epoch's progress.csv row from train_epoch()'s fields and its test's TEST_COLUMNS. time/epoch_s
    includes the test's wall time unless the test overlapped the next epoch (overlap_test)."""
    row = {**training, **{name: test[name] for name in TEST_COLUMNS}}
    row["time/cpu_s"] = training["time/cpu_s"] + test["time/cpu_s"]
    if not test_overlapped:
        row["time/epoch_s"] += test["time/test_s"]
    return {name: row[name] for name in PROGRESS_COLUMNS}


def _test_scores(tested: EpisodeBatch, agent: DDPGAgent) -> dict[str, float]:
    """Test success (at the final step) and the agent's mean Q over the test episodes' steps."""
    test_q = agent.q_value(
        tested.obs[:, :-1].reshape(-1, tested.obs.shape[-1]),
        tested.desired_goal.reshape(-1, tested.desired_goal.shape[-1]),
        tested.action.reshape(-1, tested.action.shape[-1]),
    )
    return {
        "test/success_rate": float(tested.is_success[:, -1].mean(dtype=np.float64)),
        "test/mean_q": float(test_q.mean()),
    }


def _mean(values: Iterable[float]) -> float:
    """Mean of the non-NaN values; NaN when there are none (e.g. BC loss without demos)."""
    finite = [v for v in values if not math.isnan(v)]
    return float(np.mean(finite)) if finite else math.nan
