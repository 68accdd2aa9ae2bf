"""The ``demos`` sub-commands: ``record`` demonstrations (.npz or Minari), ``video`` them, ``info`` a file.

``record`` and ``video`` play the task's scripted demonstrator through ``record_dataset``, so
``demos video --seed S`` shows exactly the episodes that ``demos record --seed S --all`` records. Bad
arguments raise ValueError, which ``dynacloth.cli.main`` prints as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from dynacloth.demos.dataset import OBSERVED_POINTS, TASK_NAMES, RecordingConfig, record_dataset
from dynacloth.demos.randomisation import MODES
from dynacloth.demos.recording import ACTION_NOISE
from dynacloth.envs import task_entry
from dynacloth.replay.demos import load_demos, read_demo_metadata, save_demos

FORMATS: tuple[str, ...] = ("npz", "minari")
VIDEO_FRAME_EVERY = 2
"""Render every 2nd control step: at 20 ms a step, a 25 fps video plays in real time."""


def add_demos_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "demos",
        help="record scripted demonstrations to a file, or make a video of the demonstrator",
        description="Scripted demonstrations: record them (.npz or Minari) or watch them (mp4, PNG strip).",
    )
    commands = parser.add_subparsers(dest="demos_command", required=True)
    _add_record_parser(commands)
    _add_video_parser(commands)
    _add_info_parser(commands)
    return parser


def _add_common_arguments(parser: argparse.ArgumentParser, noise: float, episodes: int) -> None:
    parser.add_argument("--task", required=True, help=", ".join(TASK_NAMES))
    parser.add_argument("--episodes", type=int, default=episodes, help=f"episodes (default {episodes})")
    parser.add_argument("--seed", type=int, default=0, help="episode k is reset with seed + k (default 0)")
    parser.add_argument("--randomisation", choices=MODES, default="none", help="demonstrator randomisation")
    parser.add_argument(
        "--noise", type=float, default=noise, help=f"std of the action noise, [-1, 1] units (default {noise})"
    )
    parser.add_argument("--observed-points", type=int, choices=OBSERVED_POINTS, default=8)


def _add_record_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "record",
        help="record demonstrations to an .npz (or a Minari dataset)",
        description="Play the task's scripted demonstrator with action noise and save the episodes "
        "(by default only successful ones) with their metadata.",
    )
    _add_common_arguments(parser, noise=ACTION_NOISE, episodes=20)
    parser.add_argument(
        "--out", type=Path, required=True, help="the .npz to write; with --format minari, the datasets root"
    )
    parser.add_argument("--all", action="store_true", help="keep unsuccessful episodes too")
    parser.add_argument("--format", choices=FORMATS, default="npz")
    parser.add_argument(
        "--dataset-id", default=None, help="Minari dataset id (default dynacloth/TASK/scripted-v0)"
    )
    parser.add_argument("--max-tries", type=int, default=None, help="give up after this many episodes")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_record, command="demos record")


def _add_video_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "video",
        help="render the demonstrator to an mp4 (and a PNG strip of frames)",
        description="Play the task's scripted demonstrator (no noise by default) and write an mp4.",
    )
    _add_common_arguments(parser, noise=0.0, episodes=1)
    parser.add_argument("--out", type=Path, required=True, help="the .mp4 to write")
    parser.add_argument("--strip", type=Path, default=None, help="also write a PNG of evenly spaced frames")
    parser.add_argument("--strip-frames", type=int, default=6, help="frames in the strip (default 6)")
    parser.add_argument(
        "--frame-every",
        type=int,
        default=VIDEO_FRAME_EVERY,
        help=f"render every N-th step (default {VIDEO_FRAME_EVERY}; the video always plays in real time)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_video, command="demos video")


def _add_info_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "info",
        help="validate a demonstration .npz and print its shapes and metadata",
        description="Load a demonstration file as training would (refusing a corrupt one) and describe it.",
    )
    parser.add_argument("path", type=Path)
    parser.set_defaults(func=run_info, command="demos info")


def run_record(args: argparse.Namespace) -> int:
    config = _recording_config(args, only_successful=not args.all, max_tries=args.max_tries)
    minari_target = None
    if args.format == "npz":
        _require_suffix(args.out, ".npz", "--out")
        if args.dataset_id is not None:
            raise ValueError("--dataset-id: only used with --format minari")
    else:
        from dynacloth.demos import minari_export

        if args.out.suffix:
            raise ValueError(f"--out: with --format minari, give the datasets root directory, not {args.out}")
        dataset_id = args.dataset_id or minari_export.default_dataset_id(config.task, config.randomisation)
        minari_target = minari_export.check_export_target(args.out, dataset_id)
    start = time.perf_counter()
    try:
        recorded = record_dataset(config, progress=not args.no_progress)
    except RuntimeError as error:
        print(f"dynacloth demos record: error: {error} (--all, --max-tries)", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - start
    print(_summary(recorded.metadata, elapsed))
    batch = recorded.episodes
    if minari_target is None:
        path = save_demos(args.out, batch, metadata=recorded.metadata)
        size = path.stat().st_size / 1e6
        print(
            f"wrote {path} ({batch.n_episodes} episodes x {batch.horizon} steps; obs {batch.obs.shape[-1]}, "
            f"goal {batch.desired_goal.shape[-1]}, action {batch.action.shape[-1]}; {size:.1f} MB)"
        )
        points = "" if config.observed_points == 8 else f" --observed-points {config.observed_points}"
        print(f"train with: dynacloth train --task {config.task}{points} --demos {path} --out runs/NAME")
    else:
        written = minari_export.export_minari(batch, recorded.metadata, dataset_id, args.out)
        print(f"wrote Minari dataset {dataset_id} to {written}")
        print(f"load it with: {minari_export.load_hint(args.out, dataset_id)}")
    return 0


def run_video(args: argparse.Namespace) -> int:
    from dynacloth.demos.video import Mp4Writer, StripFrames, strip_image, write_png

    config = _recording_config(args, only_successful=False, max_tries=args.episodes)
    _require_suffix(args.out, ".mp4", "--out")
    if args.strip is not None:
        _require_suffix(args.strip, ".png", "--strip")
    if args.strip_frames < 1:
        raise ValueError(f"--strip-frames: must be >= 1, got {args.strip_frames}")
    if args.frame_every < 1:
        raise ValueError(f"--frame-every: must be >= 1 step, got {args.frame_every}")
    horizon = task_entry(config.task).horizon
    per_episode = 1 + math.ceil(horizon / args.frame_every)  # FrameSink: the reset state, then every N-th
    strip = StripFrames(args.strip_frames, expected=config.episodes * per_episode) if args.strip else None
    fps = 1.0 / (_control_dt(config.env_id) * args.frame_every)
    start = time.perf_counter()
    with Mp4Writer(args.out, fps=fps) as video:

        def sink(frame: Any) -> None:
            video(frame)
            if strip is not None:
                strip(frame)

        recorded = record_dataset(
            config, progress=not args.no_progress, frame_sink=sink, frame_every=args.frame_every
        )
    elapsed = time.perf_counter() - start
    for index, episode in enumerate(recorded.played):
        print(f"episode {index} (seed {episode.seed}): {'success' if episode.success else 'failure'}")
    print(f"video: {args.out} ({video.frames} frames at {fps:g} fps, {elapsed:.1f} s)")
    if strip is not None:
        frames = strip.frames()
        image = strip_image(frames)
        write_png(args.strip, image)
        print(f"strip: {args.strip} ({len(frames)} frames, {image.shape[1]} x {image.shape[0]} px)")
    return 0


def run_info(args: argparse.Namespace) -> int:
    batch = load_demos(args.path)
    metadata = read_demo_metadata(args.path)
    final_success = float(batch.is_success[:, -1].mean())
    print(
        f"{args.path}: {batch.n_episodes} episodes x {batch.horizon} steps; obs {batch.obs.shape[-1]}, "
        f"goal {batch.desired_goal.shape[-1]}, action {batch.action.shape[-1]}; "
        f"success at the last step {100 * final_success:.0f} %"
    )
    if not metadata:
        print("no metadata (written without it)")
    for key in (
        "env_id",
        "env_kwargs",
        "randomisation",
        "action_noise",
        "seed",
        "tries",
        "versions",
        "created",
    ):
        if key in metadata:
            value = metadata[key]
            print(f"  {key}: {value if isinstance(value, str) else json.dumps(value)}")
    return 0


def _recording_config(
    args: argparse.Namespace, only_successful: bool, max_tries: int | None
) -> RecordingConfig:
    """The RecordingConfig of the parsed flags; its ValueErrors name the field, which the flag mirrors."""
    return RecordingConfig(
        task=args.task,
        episodes=args.episodes,
        seed=args.seed,
        randomisation=args.randomisation,
        noise=args.noise,
        only_successful=only_successful,
        observed_points=args.observed_points,
        max_tries=max_tries,
    )


def _control_dt(env_id: str) -> float:
    """Seconds per control step of the task's version's world, read without building the env."""
    from dynacloth.sim.versions import physics_preset

    return float(physics_preset(task_entry(env_id).version).physics.control_dt)


def _require_suffix(path: Path, suffix: str, flag: str) -> None:
    if path.suffix.lower() != suffix:
        raise ValueError(f"{flag}: must be a {suffix} file, got {path}")


def _summary(metadata: dict[str, Any], elapsed: float) -> str:
    kept, tries, successes = metadata["n_episodes"], metadata["tries"], metadata["successes"]
    if metadata["only_successful"]:
        share = 100 * kept / tries
        return f"kept {kept} successful episodes of {tries} played ({share:.0f} %) in {elapsed:.1f} s"
    return (
        f"kept {kept} episodes of {tries} played, {successes} successful "
        f"({100 * successes / tries:.0f} %) in {elapsed:.1f} s"
    )
