"""The MuJoCo Warp backend on Warp's CPU device, against the CPU backend.

Warp compiles its kernels on first use (about a minute on 2 cores, cached in ~/.cache/warp afterwards);
that cost is part of these tests. A Warp CPU step is slow (tens of ms per world and substep), so
episodes here are short; the full demonstrator episode is a slow test.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

pytest.importorskip("mujoco_warp")
torch = pytest.importorskip("torch")

from dynacloth.demos.demonstrators import scripted_demonstrator  # noqa: E402
from dynacloth.envs.vector import make_vector_env  # noqa: E402
from dynacloth.envs.warp_vector import WarpClothVectorEnv  # noqa: E402

DIAGONAL = "dynacloth/DiagonalFold-v1"
PLACING = "dynacloth/PlaceOnTable-v1"
N_WORLDS = 2


def warp_env(env_id: str = DIAGONAL, num_envs: int = N_WORLDS, **kwargs) -> WarpClothVectorEnv:
    env = gym.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        backend="warp",
        device="cpu",
        **kwargs,
    )
    assert isinstance(env, WarpClothVectorEnv)
    return env


@pytest.fixture(scope="module")
def diagonal() -> WarpClothVectorEnv:
    env = warp_env()
    yield env
    env.close()


def cpu_envs(env_id: str, n: int, seed: int, **kwargs) -> list:
    envs = [gym.make(env_id, **kwargs).unwrapped for _ in range(n)]
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    return envs


def test_spaces_are_the_cpu_backends(diagonal: WarpClothVectorEnv) -> None:
    cpu = gym.make_vec(DIAGONAL, num_envs=N_WORLDS, vectorization_mode="vector_entry_point")
    assert diagonal.observation_space == cpu.observation_space
    assert diagonal.action_space == cpu.action_space
    assert diagonal.single_observation_space == cpu.single_observation_space


def test_same_seeds_give_the_cpu_backends_start_states(diagonal: WarpClothVectorEnv) -> None:
    obs, info = diagonal.reset(seed=21)
    singles = cpu_envs(DIAGONAL, N_WORLDS, seed=21)
    for key in obs:
        expected = np.stack([env._get_obs()[key] for env in singles])
        np.testing.assert_array_equal(obs[key].numpy(), expected)
    nodes = diagonal.worlds.node_positions().numpy()
    np.testing.assert_allclose(nodes, np.stack([env.world.node_positions() for env in singles]), atol=1e-6)
    assert info["is_success"].tolist() == [False] * N_WORLDS


def test_a_slow_grasp_and_lift_stays_within_a_centimetre_of_the_cpu_backend(
    diagonal: WarpClothVectorEnv,
) -> None:
    diagonal.reset(seed=5)
    singles = cpu_envs(DIAGONAL, N_WORLDS, seed=5)
    action = np.array([0.05, 0.0, 0.1, 1.0])
    worst = 0.0
    for _ in range(25):
        obs, rewards, terminated, truncated, infos = diagonal.step(np.tile(action, (N_WORLDS, 1)))
        for env in singles:
            env.step(action)
        cpu_nodes = np.stack([env.world.node_positions() for env in singles])
        warp_nodes = diagonal.worlds.node_positions().numpy()
        worst = max(worst, float(np.linalg.norm(warp_nodes - cpu_nodes, axis=-1).max()))
    assert diagonal.worlds.grasped.tolist() == [env.world.grasped_nodes.tolist() for env in singles]
    assert worst < 0.01, f"nodes drifted {100 * worst:.2f} cm from the CPU backend"
    lifted = np.stack([env.world.gripper_positions() for env in singles])
    np.testing.assert_allclose(diagonal.worlds.gripper_positions().numpy(), lifted, atol=1e-5)
    assert not infos["sim_unstable"].any()


def test_next_step_autoreset_restarts_a_world_as_the_cpu_backend_does() -> None:
    env = warp_env(max_episode_steps=2)
    cpu = gym.make_vec(
        DIAGONAL, num_envs=N_WORLDS, vectorization_mode="vector_entry_point", max_episode_steps=2
    )
    env.reset(seed=40)
    cpu.reset(seed=40)
    actions = np.tile([0.0, 0.0, 0.2, 0.0], (N_WORLDS, 1))
    for _ in range(3):
        obs, rewards, terminated, truncated, _ = env.step(actions)
        cpu_obs, cpu_rewards, _, cpu_truncated, _ = cpu.step(actions)
        assert truncated.tolist() == cpu_truncated.tolist()
    # The third step restarted both worlds, each from its own generator's second episode.
    for key in obs:
        np.testing.assert_array_equal(obs[key].numpy(), cpu_obs[key])
    assert rewards.tolist() == cpu_rewards.tolist() == [0.0] * N_WORLDS
    env.close()


def test_a_diverged_world_is_truncated_alone_and_repeats_its_last_observation(
    diagonal: WarpClothVectorEnv,
) -> None:
    obs, _ = diagonal.reset(seed=3)
    node_dofs = diagonal.template.world.index.node_dof
    diagonal.worlds.qvel[1, node_dofs] = 100.0  # world 1's cloth flies apart at 100 m/s
    with pytest.warns(UserWarning, match="world 1: node speed"):
        after, _, _, truncated, infos = diagonal.step(np.zeros((N_WORLDS, 4)))
    assert truncated.tolist() == [False, True]
    assert infos["sim_unstable"].tolist() == [False, True]
    for key in obs:
        np.testing.assert_array_equal(after[key][1].numpy(), obs[key][1].numpy())
    restarted, rewards, _, truncated, _ = diagonal.step(np.zeros((N_WORLDS, 4)))
    assert rewards[1] == 0.0 and not truncated[1]  # the next step reset world 1 only
    assert torch.isfinite(restarted["observation"]).all()


def test_bad_actions_are_refused_with_their_worlds(diagonal: WarpClothVectorEnv) -> None:
    diagonal.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected shape \(2, 4\)"):
        diagonal.step(np.zeros((3, 4)))
    actions = np.zeros((N_WORLDS, 4))
    actions[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"worlds \[1\] are not"):
        diagonal.step(actions)


def test_batched_reward_matches_the_cpu_tasks(diagonal: WarpClothVectorEnv) -> None:
    rng = np.random.default_rng(0)
    achieved = rng.uniform(-0.1, 0.1, size=(7, 5, 3))
    desired = achieved + rng.normal(0.0, 0.04, size=achieved.shape)
    expected = diagonal.template.compute_reward(achieved, desired)
    got = diagonal.compute_reward(torch.as_tensor(achieved), torch.as_tensor(desired))
    np.testing.assert_array_equal(got.numpy(), expected)


def test_numpy_outputs_on_request() -> None:
    env = warp_env(numpy=True, num_envs=1)
    obs, info = env.reset(seed=0)
    obs, rewards, terminated, truncated, infos = env.step(np.zeros((1, 4)))
    assert isinstance(obs["observation"], np.ndarray) and obs["observation"].dtype == np.float64
    assert isinstance(rewards, np.ndarray) and isinstance(infos["is_success"], np.ndarray)
    env.close()


def test_placing_moves_both_held_corners_like_the_cpu_backend() -> None:
    env = warp_env(PLACING)
    env.reset(seed=8)
    singles = cpu_envs(PLACING, N_WORLDS, seed=8)
    action = np.array([-0.1, 0.0, 0.2])
    for _ in range(8):
        env.step(np.tile(action, (N_WORLDS, 1)))
        for single in singles:
            single.step(action)
    cpu_nodes = np.stack([single.world.node_positions() for single in singles])
    assert np.linalg.norm(env.worlds.node_positions().numpy() - cpu_nodes, axis=-1).max() < 0.01
    assert env.worlds.grasped.tolist() == [single.world.grasped_nodes.tolist() for single in singles]
    env.close()


def test_unknown_backends_and_autoreset_modes_are_refused() -> None:
    with pytest.raises(ValueError, match="backend: must be one of cpu, warp"):
        make_vector_env(DIAGONAL, 2, backend="jax")
    with pytest.raises(ValueError, match="autoreset_mode: the warp backend supports NextStep, Disabled"):
        warp_env(autoreset_mode=AutoresetMode.SAME_STEP)


@pytest.mark.slow
def test_the_diagonal_demonstrator_succeeds_on_both_backends() -> None:
    """The demonstrator's actions, played on CPU worlds, replayed open loop on Warp worlds: the gripper
    path is the same (grippers are kinematic), so the cloth decides."""
    seed = 100
    singles = cpu_envs(DIAGONAL, N_WORLDS, seed=seed)
    make_motion = scripted_demonstrator("diagonal-fold")
    motions = [make_motion(np.random.default_rng(seed + i)) for i in range(N_WORLDS)]
    for motion, env in zip(motions, singles, strict=True):
        motion.reset(env)
    env = warp_env()
    env.reset(seed=seed)
    cpu_success = [False] * N_WORLDS
    for _ in range(env.horizon):
        actions = np.stack([motion() for motion in motions])
        _, _, _, _, infos = env.step(actions)
        for i, single in enumerate(singles):
            cpu_success[i] = single.step(actions[i])[4]["is_success"]
    assert cpu_success == [True] * N_WORLDS
    assert infos["is_success"].tolist() == cpu_success
    env.close()
