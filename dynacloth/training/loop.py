"""The epoch / cycle schedule: collect episodes, train on HER batches (+ demo rows), move targets, test."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from dynacloth.agents.agent import DDPGAgent, UpdateStats
from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.buffer import EpisodeReplayBuffer
from dynacloth.replay.episode import EpisodeBatch, concatenate_episodes
from dynacloth.replay.her import RewardFn, TransitionBatch, concatenate_transitions, sample_her_transitions
from dynacloth.training.rollout import TEST_STREAM, TRAIN_STREAM, episode_seed, run_episodes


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

    def update_normalisers(self, episodes: EpisodeBatch) -> None:
        """Update obs/goal statistics from HER-relabelled transitions of episodes (as they are sampled)."""
        n = episodes.n_episodes * episodes.horizon
        batch = sample_her_transitions(episodes, n, self.config.future_p, self.reward_fn, self.rngs["sample"])
        self.agent.update_normalisers(batch.obs, batch.goal)

    def collect(self, first_episode: int) -> EpisodeBatch:
        """n_rollout_envs exploring episodes; those that did not diverge are stored in the replay buffer."""
        seeds = [
            episode_seed(self.config.seed, TRAIN_STREAM, first_episode + i)
            for i in range(self.config.n_rollout_envs)
        ]
        rng = self.rngs["explore"]
        diverged: list[int] = []
        episodes = run_episodes(
            self.envs, lambda o, g: self.agent.explore(o, g, rng), seeds, self.horizon, diverged=diverged
        )
        kept = [i for i in range(episodes.n_episodes) if i not in diverged]
        if kept:
            stored = EpisodeBatch(*(array[kept] for array in episodes))
            self.buffer.store(stored)
            self.update_normalisers(stored)
        return episodes

    def sample_batch(self) -> tuple[TransitionBatch, int]:
        """agent_batch_size agent rows, then demo_batch_size demo rows when demos are on."""
        c, rng = self.config, self.rngs["sample"]
        batch = self.buffer.sample(c.agent_batch_size, c.future_p, self.reward_fn, rng)
        if self.demo_buffer is None:
            return batch, 0
        demos = self.demo_buffer.sample(c.demo_batch_size, c.future_p, self.reward_fn, rng)
        return concatenate_transitions(batch, demos), c.demo_batch_size

    def learn(self) -> list[UpdateStats]:
        """n_batches gradient steps, then one target-network move."""
        stats = [self.agent.train_step(*self.sample_batch()) for _ in range(self.config.n_batches)]
        self.agent.update_targets()
        return stats

    def test(self, first_episode: int) -> EpisodeBatch:
        """n_test_rollouts noise-free episodes, in groups of at most len(envs)."""
        indices = range(first_episode, first_episode + self.config.n_test_rollouts)
        seeds = [episode_seed(self.config.seed, TEST_STREAM, i) for i in indices]
        groups = [seeds[i : i + len(self.envs)] for i in range(0, len(seeds), len(self.envs))]
        batches = [run_episodes(self.envs, self.agent.act, group, self.horizon) for group in groups]
        return concatenate_episodes(batches)

    def run_epoch(self, epoch: int, on_cycle: Callable[[int], None] | None = None) -> dict[str, float]:
        """Epoch `epoch` (0-based) of the schedule; returns its progress.csv row.

        on_cycle(cycle) is called after each cycle (0-based) has collected its episodes and learnt, before
        the epoch's test episodes; it only observes (a progress bar), so it cannot change the results."""
        c = self.config
        start = time.perf_counter()
        train_success: list[np.ndarray] = []
        stats: list[UpdateStats] = []
        for cycle in range(c.n_cycles):
            episodes = self.collect((epoch * c.n_cycles + cycle) * c.n_rollout_envs)
            train_success.append(episodes.is_success[:, -1])
            stats += self.learn()
            if on_cycle is not None:
                on_cycle(cycle)
        tested = self.test(epoch * c.n_test_rollouts)
        test_q = self.agent.q_value(
            tested.obs[:, :-1].reshape(-1, tested.obs.shape[-1]),
            tested.desired_goal.reshape(-1, tested.desired_goal.shape[-1]),
            tested.action.reshape(-1, tested.action.shape[-1]),
        )
        episodes_done = (epoch + 1) * c.n_cycles * c.n_rollout_envs
        return {
            "epoch": epoch,
            "test/success_rate": float(tested.is_success[:, -1].mean(dtype=np.float64)),
            "train/success_rate": float(np.concatenate(train_success).mean(dtype=np.float64)),
            "test/mean_q": float(test_q.mean()),
            "train/mean_q": _mean(s.mean_q for s in stats),
            "losses/actor": _mean(s.actor_loss for s in stats),
            "losses/critic": _mean(s.critic_loss for s in stats),
            "losses/bc": _mean(s.bc_loss for s in stats),
            "losses/q_filter_pass_rate": _mean(s.q_filter_pass_rate for s in stats),
            "time/epoch_s": time.perf_counter() - start,
            "total/env_steps": episodes_done * self.horizon,
            "total/episodes": episodes_done,
        }


def _mean(values: Iterable[float]) -> float:
    """Mean of the non-NaN values; NaN when there are none (e.g. BC loss without demos)."""
    finite = [v for v in values if not math.isnan(v)]
    return float(np.mean(finite)) if finite else math.nan
