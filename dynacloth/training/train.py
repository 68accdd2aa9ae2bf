"""train(): a run directory with params.json, progress.csv, TensorBoard scalars, checkpoints and policies."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch

from dynacloth.agents.agent import DDPGAgent, resolve_device
from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.buffer import EpisodeReplayBuffer
from dynacloth.replay.demos import load_demos, save_demos
from dynacloth.replay.episode import EpisodeBatch, validate_episode_batch
from dynacloth.training.checkpoint import (
    BEST_POLICY_FILE,
    CHECKPOINT_FILE,
    LAST_POLICY_FILE,
    epoch_policy_path,
    restore_checkpoint,
    save_checkpoint,
    save_policy,
)
from dynacloth.training.logger import PROGRESS_FILE, RunLogger, read_progress, truncate_progress
from dynacloth.training.loop import Trainer, epoch_row
from dynacloth.training.progress import TrainingProgress
from dynacloth.training.rollout import env_dims, env_horizon, make_reward_fn
from dynacloth.training.run_info import (
    FIELDS_ADDED_LATER,
    RESUME_MAY_CHANGE,
    DemosInfo,
    read_params,
    record_resume,
    write_params,
)
from dynacloth.training.run_lock import locked_run_dir

DEMOS_FILE = "demos.npz"
"""The run folder's copy of its demonstrations, which a resume loads."""


class TrainResult(NamedTuple):
    run_dir: Path
    progress: list[dict[str, float]]
    """progress.csv's rows, one per epoch, earlier (resumed-from) epochs included."""
    best_success_rate: float


def train(
    env_id: str,
    config: DDPGConfig,
    out_dir: str | os.PathLike[str],
    env_kwargs: dict[str, Any] | None = None,
    demos: EpisodeBatch | str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress_bar: bool = True,
) -> TrainResult:
    """Train config.method on gym.make(env_id, **env_kwargs) for config.n_epochs epochs into out_dir.

    demos (an EpisodeBatch or a path to a demonstration .npz) is required by the demo methods and is
    copied into the run directory. With resume=True, a run directory holding a checkpoint continues from
    it, with that run's demos, exactly as if it had never stopped; without a checkpoint it starts afresh.
    A fresh run writes params.json; a resume that has epochs to run leaves it as it is but for an entry
    appended to its ``resumes`` (see run_info). Raises RunInUseError while another process trains into
    out_dir; ValueError if a resume changes more than RESUME_MAY_CHANGE.
    """
    run_dir = Path(out_dir)
    with locked_run_dir(run_dir):
        return _train_locked(env_id, config, run_dir, env_kwargs, demos, resume, progress_bar)


def _train_locked(
    env_id: str,
    config: DDPGConfig,
    run_dir: Path,
    env_kwargs: dict[str, Any] | None,
    demos: EpisodeBatch | str | os.PathLike[str] | None,
    resume: bool,
    progress_bar: bool,
) -> TrainResult:
    env_kwargs = dict(env_kwargs or {})
    resuming = resume and (run_dir / CHECKPOINT_FILE).exists()
    if (run_dir / CHECKPOINT_FILE).exists() and not resume:
        raise FileExistsError(f"{run_dir} already holds a run: resume it or choose another output directory")
    if resuming:
        _check_resumable(run_dir, config, env_id, env_kwargs)
        demo_batch = load_demos(run_dir / DEMOS_FILE) if config.use_demos else None
    else:
        demo_batch, demos_source = _resolve_demos(config, demos)

    if config.torch_threads is not None:
        torch.set_num_threads(config.torch_threads)
    torch.manual_seed(config.seed)
    cpu_envs = 1 if config.backend == "warp" else max(config.n_rollout_envs, config.n_test_envs)
    envs = [gym.make(env_id, **env_kwargs) for _ in range(cpu_envs)]
    logger: RunLogger | None = None
    trainer: Trainer | None = None
    try:
        trainer = build_trainer(config, envs, demo_batch)
        if config.backend == "warp":
            trainer.rollout_vector = warp_vector_env(env_id, config.n_rollout_envs, config.device, env_kwargs)
            trainer.test_vector = warp_vector_env(env_id, config.n_test_envs, config.device, env_kwargs)
        untested_row = None
        if resuming:
            start, best, untested_row = restore_checkpoint(
                run_dir, trainer.agent, trainer.buffer, trainer.rngs
            )
            # Rows past the checkpoint are work a killed run logged after it; an epoch whose test the
            # checkpoint was waiting for is tested again below.
            truncate_progress(run_dir / PROGRESS_FILE, keep_epochs=start - (untested_row is not None))
            if start < config.n_epochs:
                record_resume(run_dir, config, start, torch.get_num_threads(), trainer.agent.precision)
        else:
            start, best = 0, -math.inf
            truncate_progress(run_dir / PROGRESS_FILE, keep_epochs=0)
            demos_info = None
            if demo_batch is not None:
                save_demos(run_dir / DEMOS_FILE, demo_batch)
                demos_info = DemosInfo(DEMOS_FILE, demo_batch.n_episodes, demos_source)
                # Demonstrations shape the normaliser too, relabelled like everything else.
                trainer.update_normalisers(demo_batch)
            write_params(
                run_dir,
                config,
                env_id,
                env_kwargs,
                demos_info,
                torch.get_num_threads(),
                trainer.agent.precision,
            )
        logger = RunLogger(run_dir)
        best = _run_epochs(trainer, logger, run_dir, start, best, untested_row, progress_bar)
    finally:
        if trainer is not None:
            trainer.close()
            for vector in (trainer.rollout_vector, trainer.test_vector):
                if vector is not None:
                    vector.close()
        for env in envs:
            env.close()
        if logger is not None:
            logger.close()
    return TrainResult(run_dir, read_progress(run_dir / PROGRESS_FILE), best)


def _run_epochs(
    trainer: Trainer,
    logger: RunLogger,
    run_dir: Path,
    start: int,
    best: float,
    untested_row: dict[str, float] | None,
    progress_bar: bool,
) -> float:
    """Epochs start.. of the schedule. Files are written in an order that survives a kill at any point:
    an epoch's CSV row first (a resume drops rows past the checkpoint), its policies next, and the
    checkpoint of the epochs after it last. With overlap_test, epoch e's test runs during epoch e + 1,
    and the checkpoint written at the end of epoch e holds e's row without its test (untested_row),
    which a resume tests again with the checkpoint's agent: the very policy the lost test played."""
    progress = TrainingProgress(trainer.config, start, best, enabled=progress_bar)
    in_flight: dict[str, float] | None = None  # the training row of the epoch being tested

    def record(
        training: dict[str, float], test: dict[str, float], agent: DDPGAgent, overlapped: bool
    ) -> None:
        nonlocal best
        metrics = epoch_row(training, test, test_overlapped=overlapped)
        epoch, success = int(metrics["epoch"]), metrics["test/success_rate"]
        progress.epoch_done(epoch, success, max(best, success))
        logger.log_epoch(metrics)
        save_policy(run_dir / LAST_POLICY_FILE, agent, epoch, success)
        epoch_policy_path(run_dir, epoch).parent.mkdir(exist_ok=True)
        save_policy(epoch_policy_path(run_dir, epoch), agent, epoch, success)
        if success >= best:
            best = success
            save_policy(run_dir / BEST_POLICY_FILE, agent, epoch, success)

    def finish_in_flight() -> None:
        nonlocal in_flight
        if in_flight is not None:
            test, agent = trainer.finish_test()
            training, in_flight = in_flight, None
            record(training, test, agent, overlapped=True)

    def on_cycle(epoch: int, cycle: int) -> None:
        progress.cycle_done(epoch, cycle)
        if in_flight is not None and trainer.test_ready():
            finish_in_flight()  # only writes files: what is learnt does not wait for it

    try:
        if untested_row is not None:
            record(untested_row, trainer.test_here(start - 1), trainer.agent, overlapped=True)
        for epoch in range(start, trainer.config.n_epochs):
            training = trainer.train_epoch(epoch, on_cycle=lambda cycle, e=epoch: on_cycle(e, cycle))
            if not trainer.config.overlap_test:
                record(training, trainer.test_here(epoch), trainer.agent, overlapped=False)
                save_checkpoint(run_dir, epoch + 1, trainer.agent, trainer.buffer, trainer.rngs, best)
                continue
            finish_in_flight()
            trainer.submit_test(epoch)
            in_flight = training
            save_checkpoint(
                run_dir, epoch + 1, trainer.agent, trainer.buffer, trainer.rngs, best, untested_row=training
            )
        if in_flight is not None:  # the last epoch's test: once it is recorded, so is the checkpoint
            epochs = int(in_flight["epoch"]) + 1
            finish_in_flight()
            save_checkpoint(run_dir, epochs, trainer.agent, trainer.buffer, trainer.rngs, best)
    finally:
        progress.close()
    return best


def warp_vector_env(
    env_id: str, n_worlds: int, device: str, env_kwargs: dict[str, Any]
) -> gym.vector.VectorEnv:
    """A warp-backend vector env of env_id (NumPy outputs, for the rollouts) on the learner's device."""
    from dynacloth.envs.vector import make_vector_env

    kwargs = dict(env_kwargs)
    return make_vector_env(
        env_id,
        n_worlds,
        backend="warp",
        device=str(resolve_device(device)),
        numpy=True,
        max_episode_steps=kwargs.pop("max_episode_steps", None),
        **kwargs,
    )


def build_trainer(config: DDPGConfig, envs: list[gym.Env], demos: EpisodeBatch | None) -> Trainer:
    dims, horizon = env_dims(envs[0]), env_horizon(envs[0])
    demo_buffer = None
    if demos is not None:
        demo_dims = (demos.obs.shape[-1], demos.desired_goal.shape[-1], demos.action.shape[-1])
        env_sizes = (dims.obs, dims.goal, dims.action)
        if demos.horizon != horizon or demo_dims != env_sizes:
            raise ValueError(
                f"demonstrations have T={demos.horizon} and (obs, goal, action) sizes {demo_dims}; "
                f"the env has T={horizon} and {env_sizes}"
            )
        demo_buffer = EpisodeReplayBuffer.from_episodes(demos)
    return Trainer(
        config=config,
        envs=envs,
        horizon=horizon,
        reward_fn=make_reward_fn(envs[0]),
        agent=DDPGAgent(config, dims),
        buffer=EpisodeReplayBuffer(config.buffer_size, horizon),
        demo_buffer=demo_buffer,
        rngs={
            "explore": np.random.default_rng([config.seed, 0]),
            "sample": np.random.default_rng([config.seed, 1]),
        },
    )


def _resolve_demos(
    config: DDPGConfig, demos: EpisodeBatch | str | os.PathLike[str] | None
) -> tuple[EpisodeBatch | None, str | None]:
    """(validated demos or None, the resolved path of their file or None for a batch, for params.json)."""
    if not config.use_demos:
        if demos is not None:
            raise ValueError(f"method '{config.method}' uses no demonstrations, but demos were given")
        return None, None
    if demos is None:
        raise ValueError(
            f"method '{config.method}' needs demonstrations: pass demos (a batch or an .npz path)"
        )
    if isinstance(demos, EpisodeBatch):
        return validate_episode_batch(demos, source="demos"), None
    return load_demos(demos), str(Path(demos).resolve())


def _check_resumable(run_dir: Path, config: DDPGConfig, env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Raise ValueError unless config and env match the run being resumed (params.json's ``config`` is
    the run's start, which no resume rewrites)."""
    params = read_params(run_dir)
    stored = {**FIELDS_ADDED_LATER, **params["config"]}
    changed = sorted(
        name
        for name, value in config.to_dict().items()
        if name not in RESUME_MAY_CHANGE and stored.get(name) != value
    )
    if changed:
        raise ValueError(f"cannot resume {run_dir}: config fields {changed} differ from the checkpointed run")
    if params["env_id"] != env_id or params["env_kwargs"] != env_kwargs:
        raise ValueError(
            f"cannot resume {run_dir}: it trained on {params['env_id']} {params['env_kwargs']}, "
            f"not {env_id} {env_kwargs}"
        )
