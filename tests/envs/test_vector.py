"""The vector env: Gymnasium's vector API, world-by-world identical to single envs, lone resets."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from dynacloth.envs import TASKS
from dynacloth.envs.vector import ClothVectorEnv

IDS = [t.env_id for t in TASKS]


def random_actions(space: gym.Space, steps: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(steps, *space.shape)).astype(np.float32)


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_gives_the_cloth_vector_env_and_matches_single_envs(env_id: str) -> None:
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", num_threads=2)
    assert isinstance(vec, ClothVectorEnv) and vec.num_envs == 3
    singles = [gym.make(env_id) for _ in range(3)]
    obs, _ = vec.reset(seed=11)
    assert vec.observation_space["observation"].shape == (
        3,
        *singles[0].observation_space["observation"].shape,
    )
    single_obs = [env.reset(seed=11 + i)[0] for i, env in enumerate(singles)]
    for key in obs:
        np.testing.assert_array_equal(obs[key], np.stack([o[key] for o in single_obs]))
    for actions in random_actions(vec.action_space, 15, seed=0):
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step(actions[i])
            for key in obs:
                np.testing.assert_array_equal(obs[key][i], o[key])
            assert (rewards[i], terminated[i], truncated[i]) == (r, te, tr)
            assert infos["is_success"][i] == info["is_success"]
    batch = vec.compute_reward(obs["achieved_goal"], obs["desired_goal"], None)
    assert batch.shape == (3,)
    np.testing.assert_array_equal(batch, rewards)
    vec.close()


def test_next_step_autoreset_matches_gymnasiums_sync_vector_env() -> None:
    env_id = "dynacloth/DiagonalFold-v0"
    ours = ClothVectorEnv(env_id, num_envs=2, num_threads=2, max_episode_steps=5)
    theirs = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", max_episode_steps=5)
    assert ours.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    ours.reset(seed=0)
    theirs.reset(seed=0)
    for step, actions in enumerate(random_actions(ours.action_space, 12, seed=1)):
        a, b = ours.step(actions), theirs.step(actions)
        for key in a[0]:
            np.testing.assert_array_equal(a[0][key], b[0][key], err_msg=f"step {step} {key}")
        for x, y in zip(a[1:4], b[1:4], strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {step}")
    assert ours.step(np.zeros(ours.action_space.shape))[3].sum() == 0  # step 13 is an autoreset-free step


def test_a_diverging_world_is_truncated_and_reset_alone() -> None:
    vec = ClothVectorEnv("dynacloth/SidewaysFold-v0", num_envs=3, num_threads=2)
    vec.reset(seed=5)
    zeros = np.zeros(vec.action_space.shape, dtype=np.float32)
    before, *_ = vec.step(zeros)
    world = vec.envs[1].unwrapped.world
    world.data.qvel[world.index.node_dof[0]] = 1000.0  # kick one node of world 1 far beyond physics
    with pytest.warns(UserWarning, match="diverged"):
        obs, rewards, terminated, truncated, infos = vec.step(zeros)
    np.testing.assert_array_equal(truncated, [False, True, False])
    np.testing.assert_array_equal(infos["sim_unstable"], [False, True, False])
    assert all(np.all(np.isfinite(value)) for value in obs.values())
    # The next step resets world 1 alone; the others keep going from where they were.
    reference = gym.make("dynacloth/SidewaysFold-v0")
    reference.reset(seed=5)
    reference.step(zeros[0])
    expected, *_ = reference.step(zeros[0])
    expected, *_ = reference.step(zeros[0])
    after, rewards, terminated, truncated, infos = vec.step(zeros)
    assert not truncated.any() and not infos["sim_unstable"].any()
    np.testing.assert_array_equal(after["observation"][0], expected["observation"])
    assert not np.allclose(after["observation"][1], obs["observation"][1])  # a fresh episode


def test_disabled_autoreset_refuses_to_step_a_finished_world() -> None:
    vec = ClothVectorEnv("dynacloth/DiagonalFold-v0", 2, max_episode_steps=2, autoreset_mode="Disabled")
    vec.reset(seed=0)
    zeros = np.zeros(vec.action_space.shape, dtype=np.float32)
    vec.step(zeros)
    assert vec.step(zeros)[3].all()
    with pytest.raises(RuntimeError, match="reset them"):
        vec.step(zeros)


@pytest.mark.parametrize(
    ("kwargs", "message"), [({"num_envs": 0}, "num_envs"), ({"num_envs": 2, "num_threads": 0}, "num_threads")]
)
def test_bad_vector_settings_are_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        ClothVectorEnv("dynacloth/DiagonalFold-v0", **kwargs)


def test_wrong_action_batch_is_refused() -> None:
    vec = ClothVectorEnv("dynacloth/DiagonalFold-v0", 2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected shape \(2, 4\)"):
        vec.step(np.zeros(4))


@pytest.mark.parametrize("env_id", IDS)
def test_specs_stay_serialisable(env_id: str) -> None:
    spec = gym.spec(env_id)
    assert isinstance(spec.vector_entry_point, str)
    assert (
        gym.envs.registration.EnvSpec.from_json(spec.to_json()).vector_entry_point == spec.vector_entry_point
    )
