"""evaluate(): a trained run's policy over fresh episodes, noise-free or under action noise; success with
a Wilson interval."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from dynacloth.envs.action_noise import ActionNoise, check_noise_std
from dynacloth.training.checkpoint import (
    BEST_POLICY_FILE,
    LAST_POLICY_FILE,
    SELECTED_POLICY_FILE,
    load_policy,
)
from dynacloth.training.rollout import EVAL_STREAM, env_horizon, episode_seed, run_episodes
from dynacloth.training.run_info import read_params

Z_95 = 1.959963984540054
"""Two-sided 95 % standard normal quantile."""
VIDEO_FRAME_EVERY = 2
"""Render every 2nd control step, as the demonstration videos do (at 20 ms a step: 25 fps)."""


class EvalResult(NamedTuple):
    success_rate: float
    ci_low: float
    """Lower end of the Wilson 95 % interval."""
    ci_high: float
    """Upper end of the Wilson 95 % interval."""
    episodes: int
    policy_file: Path
    video_path: Path | None
    """Where the video was written; None if none was asked for or the env cannot render."""
    seed: int
    """The evaluation seed the episodes' reset seeds were derived from."""
    policy_epoch: int
    """The epoch whose policy was played."""
    action_noise: float = 0.0
    """Std of the Gaussian noise added to the policy's velocity actions (0: none)."""
    anchor_drift: tuple[float, ...] = ()
    """Per episode, how far the task's anchor points had moved at its end (m; ClothGoalEnv.anchor_drift);
    empty for a task without anchor points."""
    drifted_successes: int = 0
    """Successful episodes whose anchor points moved more than the task's distance threshold: the goals
    were reached by moving the whole cloth, not by the task's fold."""

    @property
    def median_anchor_drift(self) -> float | None:
        return float(np.median(self.anchor_drift)) if self.anchor_drift else None


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (0, 1) for zero trials."""
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
    return max(0.0, centre - half), min(1.0, centre + half)


def evaluate(
    run_dir: str | os.PathLike[str],
    episodes: int,
    video_path: str | os.PathLike[str] | None = None,
    policy: str | os.PathLike[str] = "best",
    video_episodes: int = 3,
    seed: int | None = None,
    frame_every: int = VIDEO_FRAME_EVERY,
    n_envs: int = 2,
    video_size: tuple[int, int] | None = None,
    progress: bool = False,
    action_noise: float = 0.0,
    stream: int = EVAL_STREAM,
) -> EvalResult:
    """Run `episodes` episodes of run_dir's best (falling back to last), last or selected policy (or of a
    policy file given as a path, e.g. one of the run's policies/epoch_*.pt), noise-free or, with
    action_noise > 0, with that std of Gaussian noise on its velocity actions (ActionNoise: as the
    recorded demonstrations have it, drawn from each episode's reset seed).

    Reset seeds come from a stream of their own (`stream`; select_policy() validates on another), so these
    episodes differ from training and test ones; seed defaults to the run's seed. With video_path, the
    first video_episodes episodes are recorded, a frame every frame_every steps, at video_fps(env,
    frame_every): the video plays in real time. The other episodes are played n_envs at a time, one thread
    an env; episode k is reset with the same seed whatever n_envs is, and each env's action is computed
    alone (act_row_by_row), so the score does not depend on n_envs or on the video. video_size (width,
    height) renders the video at that size instead of the env's default, for envs that take render_width
    and render_height (the cloth envs do); a .gif path writes a GIF. progress shows a bar over the
    episodes with the successes so far.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"no such run folder: {run_dir}")
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if frame_every < 1:
        raise ValueError(f"frame_every: must be >= 1 step, got {frame_every}")
    if n_envs < 1:
        raise ValueError(f"n_envs must be at least 1, got {n_envs}")
    action_noise = check_noise_std(action_noise, "action_noise")
    policy_file = resolve_policy_file(run_dir, policy)
    params = read_params(run_dir)
    agent, policy_info = load_policy(policy_file)
    seed = agent.config.seed if seed is None else seed
    env, frames = _make_env(params["env_id"], params["env_kwargs"], video_path is not None, video_size)
    recorded = min(video_episodes, episodes) if frames is not None else 0
    extra = min(n_envs, episodes) - 1
    envs = [env] + [gym.make(params["env_id"], **params["env_kwargs"]) for _ in range(extra)]
    if action_noise > 0.0:
        envs = [ActionNoise(each, action_noise) for each in envs]
        env = envs[0]
    bar = tqdm(total=episodes, desc="evaluating", unit="episode", disable=not progress)
    try:
        horizon = env_horizon(env)
        seeds = [episode_seed(seed, stream, index) for index in range(episodes)]
        # Recorded episodes are played alone on the rendering env; the rest n_envs at a time.
        groups = [seeds[i : i + 1] for i in range(recorded)]
        groups += [seeds[i : i + len(envs)] for i in range(recorded, episodes, len(envs))]
        successes, drifts, drifted_successes = 0, [], 0
        threshold = float(getattr(env.unwrapped, "distance_threshold", np.inf))
        for index, group in enumerate(groups):
            recording = frames if index < recorded else None
            batch = run_episodes(
                envs, agent.act_row_by_row, group, horizon, recording, frame_every=frame_every
            )
            successes += int(batch.is_success[:, -1].sum())
            for each, solved in zip(envs, batch.is_success[:, -1], strict=False):
                measure = getattr(each.unwrapped, "anchor_drift", None)
                drift = measure() if measure is not None else None  # at the episode's end, before a reset
                if drift is not None:
                    drifts.append(drift)
                    drifted_successes += int(bool(solved) and drift > threshold)
            bar.update(len(group))
            bar.set_postfix_str(f"{successes} solved", refresh=False)
        fps = video_fps(env, frame_every)
    finally:
        for each in envs:
            each.close()
        bar.close()
    written = _write_video(Path(video_path), frames, fps) if video_path is not None and frames else None
    low, high = wilson_interval(successes, episodes)
    return EvalResult(
        successes / episodes,
        low,
        high,
        episodes,
        policy_file,
        written,
        seed,
        int(policy_info["epoch"]),
        action_noise,
        tuple(drifts),
        drifted_successes,
    )


POLICY_NAMES = {
    "best": (BEST_POLICY_FILE, LAST_POLICY_FILE),
    "last": (LAST_POLICY_FILE,),
    "selected": (SELECTED_POLICY_FILE,),
}
"""evaluate()'s policy names, each with the files it reads, the first present."""


def resolve_policy_file(run_dir: Path, policy: str | os.PathLike[str]) -> Path:
    """The file evaluate() plays for a policy name (POLICY_NAMES) or a policy file's path."""
    if not isinstance(policy, str):
        if not Path(policy).is_file():
            raise FileNotFoundError(f"no such policy file: {policy}")
        return Path(policy)
    if policy not in POLICY_NAMES:
        raise ValueError(f"policy must be one of {', '.join(map(repr, POLICY_NAMES))}, got {policy!r}")
    names = POLICY_NAMES[policy]
    for name in names:
        if (run_dir / name).is_file():
            return run_dir / name
    if policy == "selected":
        raise FileNotFoundError(f"{run_dir} holds no {SELECTED_POLICY_FILE}: run `dynacloth select` first")
    raise FileNotFoundError(f"{run_dir} holds no {' or '.join(names)}: has it finished an epoch?")


def _make_env(
    env_id: str, env_kwargs: dict[str, Any], want_video: bool, video_size: tuple[int, int] | None = None
) -> tuple[gym.Env, list[Any] | None]:
    """The env, and a frame list when a video is wanted and the env renders rgb_array frames."""
    if not want_video:
        return gym.make(env_id, **env_kwargs), None
    size = {} if video_size is None else {"render_width": video_size[0], "render_height": video_size[1]}
    try:
        env = gym.make(env_id, render_mode="rgb_array", **size, **env_kwargs)
    except (TypeError, ValueError, gym.error.Error) as error:
        warnings.warn(f"{env_id} cannot render rgb_array frames ({error}); no video is written", stacklevel=3)
        return gym.make(env_id, **env_kwargs), None
    try:
        env.reset(seed=0)
        frame = env.render()
    except Exception as error:  # rendering backends fail in many ways (no GL context, no display...)
        warnings.warn(f"rendering {env_id} failed ({error!r}); no video is written", stacklevel=3)
        env.close()
        return gym.make(env_id, **env_kwargs), None
    if not isinstance(frame, np.ndarray) or frame.ndim != 3:
        warnings.warn(f"{env_id} render() gave no rgb_array frame; no video is written", stacklevel=3)
        return env, None
    return env, []


def control_dt(env: gym.Env) -> float:
    """Simulated seconds per env step: the cloth world's control_dt; else the env's ``dt`` (as MuJoCo's
    Gymnasium envs have); else 1 / metadata["render_fps"] (Gymnasium's frames-per-step convention)."""
    unwrapped = env.unwrapped
    world_config = getattr(unwrapped, "world_config", None)
    if world_config is not None:
        return float(world_config.physics.control_dt)
    dt = getattr(unwrapped, "dt", None)
    if isinstance(dt, int | float) and dt > 0:
        return float(dt)
    return 1.0 / float(env.metadata.get("render_fps") or 30)


def video_fps(env: gym.Env, frame_every: int) -> float:
    """Frames per simulated second of a video with a frame every frame_every steps: it plays in real time."""
    return 1.0 / (control_dt(env) * frame_every)


def _write_video(path: Path, frames: list[Any], fps: float) -> Path:
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(path, [np.asarray(frame, dtype=np.uint8) for frame in frames], fps=fps)
    return path
