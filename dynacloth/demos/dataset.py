"""Recording a demonstration dataset: the scripted demonstrator played on a task, with its provenance.

``record_dataset`` plays ``scripted_demonstrator(task, randomisation)`` through ``record_episodes`` and
returns the episodes together with the metadata that ``save_demos`` stores beside them: enough to say
how the file was made and to make it again (same task, env kwargs, seed, randomisation and noise give
the same episodes on the same versions).
"""

from __future__ import annotations

import datetime
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from tqdm import tqdm

import dynacloth
from dynacloth.demos.demonstrators import scripted_demonstrator
from dynacloth.demos.episode_log import EpisodeLog, FrameSink, PlayedEpisode
from dynacloth.demos.randomisation import MODES
from dynacloth.demos.recording import ACTION_NOISE, record_episodes
from dynacloth.envs import TASK_NAMES, task_entry
from dynacloth.replay.episode import EpisodeBatch

METADATA_FORMAT = "dynacloth-demos"
METADATA_VERSION = 1
"""Bumped when a metadata key changes meaning; readers should tolerate keys they do not know."""

OBSERVED_POINTS: tuple[int, ...] = (4, 8, 12)


@dataclass(frozen=True)
class RecordingConfig:
    """What to record: a task's scripted demonstrator, how it is perturbed, and how many episodes."""

    task: str
    """Registered command-line task name: ``diagonal-fold``, ``sideways-fold`` or ``place-on-table``."""
    episodes: int = 20
    """Number of episodes to keep."""
    seed: int = 0
    """Episode k is reset with ``seed + k``; the noise and the randomisation come from a generator seeded
    with ``seed``."""
    randomisation: str = "none"
    """Demonstrator randomisation (Table 1): ``none``, ``speed``, ``trajectory``, ``speed+trajectory``."""
    noise: float = ACTION_NOISE
    """Std of the Gaussian noise added to the velocity part of every action ([-1, 1] units)."""
    only_successful: bool = True
    """Keep only episodes whose last step is a success (played until ``episodes`` are kept)."""
    observed_points: int = 8
    """Observed cloth points k of the environment (4, 8 or 12)."""
    max_tries: int | None = None
    """Most episodes to play before giving up; None means 50 per kept episode."""

    def __post_init__(self) -> None:
        if self.task not in TASK_NAMES:
            task_entry(self.task)  # an unknown name raises the message every sub-command gives
            raise ValueError(
                f"task: recordings take a full command-line task name ({', '.join(TASK_NAMES)}), "
                f"not an alias or a Gymnasium id; got {self.task!r}"
            )
        if not isinstance(self.episodes, int) or self.episodes < 1:
            raise ValueError(f"episodes: must be an int >= 1, got {self.episodes!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: must be an int >= 0, got {self.seed!r}")
        if self.randomisation not in MODES:
            raise ValueError(f"randomisation: must be one of {', '.join(MODES)}, got {self.randomisation!r}")
        if not (isinstance(self.noise, (int, float)) and math.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise: must be a finite number >= 0, got {self.noise!r}")
        if self.observed_points not in OBSERVED_POINTS:
            raise ValueError(f"observed_points: must be one of 4, 8, 12, got {self.observed_points!r}")
        if self.max_tries is not None and (
            not isinstance(self.max_tries, int) or self.max_tries < self.episodes
        ):
            raise ValueError(
                f"max_tries: must be an int >= episodes ({self.episodes}), got {self.max_tries!r}"
            )

    @property
    def env_id(self) -> str:
        return task_entry(self.task).env_id

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``gym.make`` (JSON-serialisable, so they go into the metadata)."""
        return {"observed_points": self.observed_points}


class RecordedDemos(NamedTuple):
    """The kept episodes, every episode played, and the metadata describing the recording."""

    episodes: EpisodeBatch
    played: list[PlayedEpisode]
    metadata: dict[str, Any]


def record_dataset(
    config: RecordingConfig,
    progress: bool = True,
    frame_sink: Callable[[np.ndarray], None] | None = None,
    frame_every: int = 2,
) -> RecordedDemos:
    """Play the task's scripted demonstrator until ``config.episodes`` episodes are kept.

    With ``progress`` a tqdm bar counts kept episodes. With ``frame_sink`` the env renders, and every
    ``frame_every``-th state of every played episode (as ``FrameSink`` says) is passed to it.
    Raises RuntimeError (from ``record_episodes``) when ``max_tries`` episodes yield too few successes.
    """
    render_mode = "rgb_array" if frame_sink is not None else None
    base = gym.make(config.env_id, render_mode=render_mode, **config.env_kwargs)
    bar = tqdm(total=config.episodes, desc=f"{config.task} demos", unit="episode", disable=not progress)

    def tick(episode: PlayedEpisode) -> None:
        bar.set_postfix(played=len(log.episodes), refresh=False)
        bar.update(1 if episode.success or not config.only_successful else 0)

    env: gym.Env = base if frame_sink is None else FrameSink(base, frame_sink, every=frame_every)
    log = EpisodeLog(env, on_episode_end=tick)
    make_motion = scripted_demonstrator(
        config.task, config.randomisation, max_speed=base.unwrapped.world_config.gripper.max_speed
    )
    try:
        batch, tries = record_episodes(
            log,
            make_motion,
            config.episodes,
            seed=config.seed,
            action_noise=config.noise,
            only_successful=config.only_successful,
            max_tries=config.max_tries,
        )
    finally:
        bar.close()
        log.close()
    metadata = recording_metadata(config, log.episodes, tries)
    if len(metadata["episode_seeds"]) != batch.n_episodes:
        raise RuntimeError(
            f"{batch.n_episodes} episodes were kept but {len(metadata['episode_seeds'])} finished as kept; "
            "record_episodes and EpisodeLog disagree on which episodes succeeded"
        )
    return RecordedDemos(batch, list(log.episodes), metadata)


def recording_metadata(config: RecordingConfig, played: list[PlayedEpisode], tries: int) -> dict[str, Any]:
    """The JSON-serialisable description saved with a recording (see docs/demonstrations.md)."""
    kept = [e for e in played if e.success or not config.only_successful]
    return {
        "format": METADATA_FORMAT,
        "format_version": METADATA_VERSION,
        "env_id": config.env_id,
        "env_kwargs": config.env_kwargs,
        "task": config.task,
        "demonstrator": "scripted",
        "randomisation": config.randomisation,
        "action_noise": float(config.noise),
        "seed": config.seed,
        "n_episodes": config.episodes,
        "only_successful": config.only_successful,
        "tries": tries,
        "successes": sum(e.success for e in played),
        # record_episodes keeps episodes in the order played, so these are the kept episodes' reset seeds.
        "episode_seeds": [e.seed for e in kept],
        "versions": {
            "dynacloth": dynacloth.__version__,
            "mujoco": mujoco.__version__,
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
        },
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
