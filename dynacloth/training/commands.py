"""The ``train``, ``evaluate`` and ``select`` sub-commands, added to the CLI's argparse subparsers.

Each parser sets ``func``: a handler taking the parsed namespace and returning an exit code.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from dynacloth.agents.config import BACKENDS, METHODS, DDPGConfig, parse_overrides
from dynacloth.replay.episode import EpisodeBatch

DEFAULT_DEMO_EPISODES = 20
"""Demonstrations recorded when a demo method runs without --demos (the paper's 20)."""


def add_train_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "train",
        help="train a DDPG(+HER)(+demos) agent on a task",
        description="Train an agent; writes params.json, progress.csv, checkpoints and policies to --out.",
    )
    parser.add_argument("--task", required=True, help="task name (e.g. diagonal-fold) or a gym id with '/'")
    parser.add_argument("--method", choices=METHODS, default="ddpg-demo-her")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--epochs", type=int, default=DDPGConfig.n_epochs)
    parser.add_argument("--out", type=Path, required=True, help="run directory")
    parser.add_argument(
        "--observed-points",
        type=int,
        default=None,
        help="cloth nodes in the observation (passed to the env as observed_points)",
    )
    parser.add_argument("--demos", type=Path, default=None, help="demonstration .npz (demo methods)")
    parser.add_argument(
        "--demo-episodes",
        type=int,
        default=None,
        metavar="N",
        help=f"record N demonstrations instead of the paper's {DEFAULT_DEMO_EPISODES} (demo methods, "
        "without --demos)",
    )
    parser.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    parser.add_argument("--n-rollout-envs", type=int, default=DDPGConfig.n_rollout_envs)
    parser.add_argument("--device", choices=("cpu", "cuda", "auto"), default=DDPGConfig.device)
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default=DDPGConfig.backend,
        help="simulation: cpu (MuJoCo) or warp (MuJoCo Warp on --device; turns both overlaps off)",
    )
    parser.add_argument(
        "--torch-threads", type=int, default=DDPGConfig.torch_threads, help="torch CPU threads"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="extend",
        nargs="+",
        default=[],
        metavar="FIELD=VALUE",
        help="override any DDPGConfig field, e.g. --set batch_size=256 hidden_layers=3 (repeatable)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_train)
    return parser


def add_evaluate_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "evaluate",
        help="measure a trained policy's success rate",
        description="Run a trained run's policy (without noise unless --action-noise); print its success "
        "rate with a 95% interval.",
    )
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument(
        "--video", type=Path, default=None, help="write a video (.mp4 or .gif) of the first episodes"
    )
    parser.add_argument("--video-episodes", type=int, default=3)
    parser.add_argument(
        "--video-size",
        type=_video_size,
        default=None,
        metavar="WxH",
        help="render the video at this size, e.g. 320x240 (default: the env's, 640x480 for cloth)",
    )
    parser.add_argument(
        "--frame-every",
        type=int,
        default=2,
        help="render every N-th step of the video (default 2; the video always plays in real time)",
    )
    parser.add_argument(
        "--policy",
        choices=("best", "last", "selected"),
        default="best",
        help="best: the epoch of highest test success (default); last; selected: `dynacloth select`'s choice",
    )
    parser.add_argument("--seed", type=int, default=None, help="evaluation seed (default: the run's)")
    parser.add_argument(
        "--envs", type=int, default=2, help="episodes played side by side, one thread each (default 2)"
    )
    parser.add_argument(
        "--action-noise",
        type=float,
        default=0.0,
        metavar="STD",
        help="add Gaussian noise of this std to the policy's velocity actions, as the recorded "
        "demonstrations have (0.1; default 0: none)",
    )
    parser.add_argument(
        "--save",
        action="store_true",
        help="record the result in RUN_DIR/evaluations.json (kept with the run's small files)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_evaluate)
    return parser


def add_select_parser(subparsers: Any) -> argparse.ArgumentParser:
    from dynacloth.training.select import DEFAULT_CANDIDATES, DEFAULT_EPISODES

    parser = subparsers.add_parser(
        "select",
        help="choose a run's policy on validation episodes",
        description="Play a run's last epoch and its epochs of highest test success on validation "
        "episodes (a seed stream evaluate never plays), and keep the best as selected_policy.pt; then "
        "`dynacloth evaluate RUN --policy selected` measures it on fresh episodes.",
    )
    parser.add_argument("run_dirs", type=Path, nargs="+", metavar="run_dir")
    parser.add_argument(
        "--candidates",
        type=int,
        default=DEFAULT_CANDIDATES,
        help=f"epochs played: the last and the others of highest test success (default {DEFAULT_CANDIDATES})",
    )
    parser.add_argument(
        "--episodes", type=int, default=DEFAULT_EPISODES, help=f"per candidate (default {DEFAULT_EPISODES})"
    )
    parser.add_argument("--seed", type=int, default=None, help="validation seed (default: the run's)")
    parser.add_argument("--envs", type=int, default=2, help="episodes played side by side (default 2)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_select)
    return parser


def resolve_env_id(task: str, version: str | None = None) -> str:
    """dynacloth.envs.resolve_task_id(task, version): the Gymnasium id of a task name, a dynacloth id checked
    against the tasks (task_entry's ValueError if it is none), any other id as is (it may be registered
    later, e.g. by a sweep's worker)."""
    from dynacloth.envs import resolve_task_id  # lazy: the envs pull in MuJoCo

    return resolve_task_id(task, version)


def require_registered(task: str, env_id: str) -> None:
    """ValueError with task_entry's unknown-task message (the wording every sub-command uses) unless
    Gymnasium knows env_id; so a mistyped id is not a Gymnasium traceback at gym.make. "module:id" ids
    pass: gym.make registers them by importing the module."""
    import gymnasium as gym

    from dynacloth.envs import task_entry

    if ":" not in env_id and env_id not in gym.registry:
        task_entry(task)  # raises; a dynacloth task is always registered, so it never returns here
        raise ValueError(f"{env_id} is not a registered Gymnasium id")


def default_demos(
    env_id: str, env_kwargs: dict[str, Any], seed: int, n_episodes: int = DEFAULT_DEMO_EPISODES
) -> EpisodeBatch | Path:
    """dynacloth.demos.record_default_demos(...) if the demonstrators provide it; ValueError if not.
    A recording of n episodes begins with the n - 1 episodes' recording (the same seed's tries, in order)."""
    check_demo_episodes(n_episodes)
    try:
        from dynacloth.demos import record_default_demos  # type: ignore[attr-defined]
    except ImportError as error:
        raise ValueError(
            f"no scripted demonstrator is available for {env_id} ({error}); "
            "pass --demos PATH to a demonstration .npz"
        ) from error
    recorded = record_default_demos(env_id, env_kwargs, n_episodes=n_episodes, seed=seed)
    if isinstance(recorded, EpisodeBatch | str | Path):
        return Path(recorded) if isinstance(recorded, str) else recorded
    if isinstance(recorded, Mapping):
        return EpisodeBatch(**{key: recorded[key] for key in EpisodeBatch._fields})
    raise ValueError(f"record_default_demos returned {type(recorded).__name__}, not demonstrations")


def check_demo_episodes(n_episodes: Any) -> int:
    """n_episodes itself if it is a number of demonstrations to record (an int >= 1), else ValueError."""
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"demo_episodes: must be an integer >= 1, got {n_episodes!r}")
    return n_episodes


def config_from_args(args: argparse.Namespace) -> DDPGConfig:
    """The paper's defaults with the command line's method, seed, epochs, rollout envs, device and
    --set overrides (which win over the named options)."""
    named = {
        "method": args.method,
        "seed": args.seed,
        "n_epochs": args.epochs,
        "n_rollout_envs": args.n_rollout_envs,
        "device": args.device,
        "torch_threads": args.torch_threads,
        "backend": getattr(args, "backend", DDPGConfig.backend),
    }
    if named["backend"] == "warp":  # the warp worlds are stepped in the learner's process
        named["overlap_collection"] = named["overlap_test"] = False
    return DDPGConfig(**{**named, **parse_overrides(getattr(args, "overrides", []))})


def run_train(args: argparse.Namespace) -> int:
    # Lazy imports keep `dynacloth --help` from loading torch.
    from dynacloth.training.checkpoint import CHECKPOINT_FILE
    from dynacloth.training.run_info import check_recorded_demos
    from dynacloth.training.run_lock import RunInUseError, check_run_dir_free
    from dynacloth.training.train import train

    try:
        config = config_from_args(args)
        check_run_dir_free(args.out)
        if args.demos is not None and not config.use_demos:
            raise ValueError(f"--demos was given, but method {config.method} uses no demonstrations")
        n_demos = args.demo_episodes
        if n_demos is not None:
            if not config.use_demos:
                raise ValueError(
                    f"--demo-episodes was given, but method {config.method} uses no demonstrations"
                )
            if args.demos is not None:
                raise ValueError(
                    "--demo-episodes records demonstrations; --demos names a file of them: give one"
                )
            check_demo_episodes(n_demos)
        env_id = resolve_env_id(args.task)
        require_registered(args.task, env_id)
        env_kwargs = {} if args.observed_points is None else {"observed_points": args.observed_points}
        demos: EpisodeBatch | Path | None = None
        resuming = args.resume and (args.out / CHECKPOINT_FILE).exists()
        if resuming and n_demos is not None:
            check_recorded_demos(args.out, n_demos)
        if config.use_demos and not resuming:
            n_demos = DEFAULT_DEMO_EPISODES if n_demos is None else n_demos
            demos = (
                args.demos
                if args.demos is not None
                else default_demos(env_id, env_kwargs, args.seed, n_demos)
            )
        result = train(
            env_id,
            config,
            args.out,
            env_kwargs=env_kwargs,
            demos=demos,
            resume=args.resume,
            progress_bar=not args.no_progress,
        )
    except (ValueError, FileExistsError, FileNotFoundError, RunInUseError) as error:
        print(f"dynacloth train: error: {error}", file=sys.stderr)
        return 2
    last = result.progress[-1]["test/success_rate"] if result.progress else float("nan")
    print(
        f"{result.run_dir}: {len(result.progress)} epochs, last test success {last:.2f}, "
        f"best {result.best_success_rate:.2f}"
    )
    return 0


def _video_size(text: str) -> tuple[int, int]:
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit() or int(width) < 16 or int(height) < 16:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT of at least 16x16 pixels, got {text!r}")
    return int(width), int(height)


def run_evaluate(args: argparse.Namespace) -> int:
    from dynacloth.training.evaluate import evaluate

    try:
        result = evaluate(
            args.run_dir,
            args.episodes,
            video_path=args.video,
            policy=args.policy,
            video_episodes=args.video_episodes,
            seed=args.seed,
            frame_every=args.frame_every,
            n_envs=args.envs,
            video_size=args.video_size,
            progress=not args.no_progress,
            action_noise=args.action_noise,
        )
    except (ValueError, FileNotFoundError) as error:
        print(f"dynacloth evaluate: error: {error}", file=sys.stderr)
        return 2
    noise = f", action noise {result.action_noise:g}" if result.action_noise else ""
    print(
        f"success {result.success_rate:.3f} (95% CI {result.ci_low:.3f}-{result.ci_high:.3f}) "
        f"over {result.episodes} episodes with {result.policy_file.name} (epoch {result.policy_epoch}, "
        f"seed {result.seed}{noise})"
    )
    if result.anchor_drift:
        solved = round(result.success_rate * result.episodes)
        drift = 100 * result.median_anchor_drift
        slid = (
            f"; {result.drifted_successes} of {solved} successes moved them beyond the goal threshold,"
            " reaching the goals by moving the whole cloth"
            if solved
            else ""
        )
        print(
            f"the cloth's anchor points (where a fold leaves them) moved {drift:.1f} cm"
            f" (median; max {100 * max(result.anchor_drift):.1f}){slid}"
        )
    if args.save:
        from dynacloth.training.evaluation_log import record_evaluation

        saved = record_evaluation(args.run_dir, result)
        print(f"recorded in {saved}")
    if result.video_path is not None:
        print(f"video: {result.video_path}")
    return 0


def run_select(args: argparse.Namespace) -> int:
    from dynacloth.training.select import select_policy

    for run_dir in args.run_dirs:
        try:
            selection = select_policy(
                run_dir,
                count=args.candidates,
                episodes=args.episodes,
                seed=args.seed,
                n_envs=args.envs,
                progress=not args.no_progress,
            )
        except (ValueError, FileNotFoundError) as error:
            print(f"dynacloth select: error: {error}", file=sys.stderr)
            return 2
        print(f"{run_dir}:")
        for entry in selection.scores:
            mark = "  <- selected" if entry["epoch"] == selection.chosen.epoch else ""
            print(
                f"  epoch {entry['epoch']:>4}: test {entry['test_success_rate']:.2f}, validation "
                f"{entry['validation_success_rate']:.2f} ({entry['ci_low']:.2f}-{entry['ci_high']:.2f}){mark}"
            )
        print(f"  wrote {selection.path} (its validation score is biased upwards: evaluate it)")
    return 0
