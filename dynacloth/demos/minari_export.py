"""Export of recorded demonstrations as a Minari dataset (``pip install "dynacloth[minari]"``).

Each episode of an ``EpisodeBatch`` becomes one Minari episode of T steps:

- ``observations``: a dict {observation, achieved_goal, desired_goal} of T + 1 entries, as the env
  returns them (``desired_goal``'s last entry repeats the goal of the last step);
- ``actions``: the T actions taken;
- ``rewards``: ``compute_reward(achieved_goal[t + 1], desired_goal[t], {})``, recomputed from the stored
  goals (the batch does not keep rewards);
- ``terminations``: all False (the tasks never terminate); ``truncations``: True at the last step only;
- ``infos``: {"is_success": T + 1 booleans}, the reset state first, as Minari's DataCollector records.

Arrays take the dtypes of the env's spaces (float64 observations, float32 actions). The recording
metadata is stored as JSON under the dataset metadata key ``dynacloth``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from dynacloth.replay.episode import EpisodeBatch

INSTALL_HINT = (
    "Minari export needs the minari package with HDF5 support: "
    'install dynacloth[minari] (pip install "dynacloth[minari]")'
)


def default_dataset_id(task: str, randomisation: str = "none") -> str:
    """``dynacloth/<task>/scripted-v0``; a randomised demonstrator adds its mode (``scripted-speed-v0``)."""
    mode = "" if randomisation == "none" else "-" + randomisation.replace("+", "-")
    return f"dynacloth/{task}/scripted{mode}-v0"


def check_export_target(root: str | os.PathLike[str], dataset_id: str) -> Path:
    """The dataset's directory under ``root``; ValueError if Minari is missing, the id is malformed or the
    dataset exists already (Minari never overwrites one). Cheap: call it before recording."""
    _import_minari()
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        parse_dataset_id(dataset_id)
    except ValueError as error:
        raise ValueError(f"dataset id {dataset_id!r}: {error}") from None
    target = Path(root) / dataset_id
    if target.exists():
        raise ValueError(f"Minari dataset {target} already exists; choose another dataset id or delete it")
    return target


def episode_buffers(batch: EpisodeBatch, env: gym.Env, seeds: list[int | None] | None = None) -> list[Any]:
    """One ``minari.data_collector.EpisodeBuffer`` per episode of ``batch``, recorded on ``env``."""
    _import_minari()
    from minari.data_collector import EpisodeBuffer

    spaces = env.observation_space
    action_dtype = env.action_space.dtype
    compute_reward = env.unwrapped.compute_reward
    if seeds is not None and len(seeds) != batch.n_episodes:
        raise ValueError(f"seeds: expected {batch.n_episodes} (one per episode), got {len(seeds)}")
    buffers = []
    for index in range(batch.n_episodes):
        achieved = batch.achieved_goal[index].astype(np.float64)
        desired = batch.desired_goal[index].astype(np.float64)
        # The reward of step t depends on the *next* achieved goal and the goal the policy was given.
        rewards = compute_reward(achieved[1:], desired, {})
        desired_states = np.concatenate([desired, desired[-1:]])
        reset_success = compute_reward(achieved[0], desired[0], {}) == 0.0
        truncations = np.zeros(batch.horizon, dtype=bool)
        truncations[-1] = True
        observations = {
            "observation": batch.obs[index].astype(spaces["observation"].dtype),
            "achieved_goal": achieved.astype(spaces["achieved_goal"].dtype),
            "desired_goal": desired_states.astype(spaces["desired_goal"].dtype),
        }
        buffers.append(
            EpisodeBuffer(
                id=index,
                seed=None if seeds is None else seeds[index],
                observations=observations,
                actions=batch.action[index].astype(action_dtype),
                rewards=rewards.astype(np.float64),
                terminations=np.zeros(batch.horizon, dtype=bool),
                truncations=truncations,
                infos={"is_success": np.concatenate([[reset_success], batch.is_success[index] > 0.5])},
            )
        )
    return buffers


def export_minari(
    batch: EpisodeBatch, metadata: dict[str, Any], dataset_id: str, root: str | os.PathLike[str]
) -> Path:
    """Write ``batch`` as the Minari dataset ``dataset_id`` under the datasets directory ``root``.

    ``metadata`` is the recording's (``record_dataset``): its ``env_id`` and ``env_kwargs`` rebuild the
    env whose spec and spaces the dataset records, its ``episode_seeds`` become the episodes' seeds.
    Returns the dataset's directory; a failed export removes what it had written.
    """
    minari = _import_minari()
    root = Path(root).resolve()
    target = check_export_target(root, dataset_id)
    env = gym.make(metadata["env_id"], **metadata.get("env_kwargs", {}))
    try:
        buffers = episode_buffers(batch, env, metadata.get("episode_seeds"))
        with _datasets_path(root), warnings.catch_warnings():
            # Minari warns about every provenance field left empty; the recording metadata holds ours.
            warnings.filterwarnings(
                "ignore", message=r"`(author|author_email|code_permalink)` is set to None"
            )
            dataset = minari.create_dataset_from_buffers(
                dataset_id,
                buffers,
                env=env,
                eval_env=env.spec,
                algorithm_name=f"dynacloth scripted demonstrator ({metadata.get('randomisation')})",
                description=_description(metadata),
                requirements=_requirements(metadata),
            )
            dataset.storage.update_metadata({"dynacloth": json.dumps(metadata, sort_keys=True)})
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise
    finally:
        env.close()
    return target


def load_hint(root: str | os.PathLike[str], dataset_id: str) -> str:
    """A shell line that loads the exported dataset."""
    return (
        f"MINARI_DATASETS_PATH={Path(root).resolve()} python -c "
        f"\"import minari; print(minari.load_dataset('{dataset_id}'))\""
    )


def _requirements(metadata: dict[str, Any]) -> list[str] | None:
    version = metadata.get("versions", {}).get("dynacloth")
    return [f"dynacloth=={version}"] if version else None


def _description(metadata: dict[str, Any]) -> str:
    return (
        f"{metadata.get('n_episodes')} episodes of {metadata.get('env_id')} played by the scripted "
        f"demonstrator (randomisation {metadata.get('randomisation')}, action noise "
        f"{metadata.get('action_noise')}, seed {metadata.get('seed')}, "
        f"{'successful episodes only' if metadata.get('only_successful') else 'every episode played'})."
    )


@contextlib.contextmanager
def _datasets_path(root: Path) -> Iterator[None]:
    """Point Minari at ``root`` for the duration (it reads MINARI_DATASETS_PATH on every call)."""
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if previous is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def _import_minari() -> Any:
    try:
        import h5py  # noqa: F401  (Minari's default storage; imported by minari only when writing)
        import minari
    except ModuleNotFoundError as error:
        if error.name not in ("minari", "h5py"):
            raise
        raise ValueError(INSTALL_HINT) from None
    return minari
