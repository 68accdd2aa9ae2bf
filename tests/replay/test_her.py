import numpy as np
import pytest

from dynacloth.replay.episode import EpisodeBatch
from dynacloth.replay.her import future_probability, sample_her_indices, sample_her_transitions

E, T, THRESHOLD = 6, 15, 0.5


def coded_episodes() -> EpisodeBatch:
    """achieved_goal[e, t] = (e, t) and obs[e, t] = (e, t, -1), so every sampled value names its origin."""
    e, t = np.meshgrid(np.arange(E), np.arange(T + 1), indexing="ij")
    achieved = np.stack([e, t], axis=-1).astype(np.float32)
    return EpisodeBatch(
        obs=np.concatenate([achieved, -np.ones((E, T + 1, 1))], axis=-1).astype(np.float32),
        achieved_goal=achieved,
        desired_goal=np.full((E, T, 2), 100.0, dtype=np.float32),
        action=np.stack([e[:, :T], t[:, :T]], axis=-1).astype(np.float32),
        is_success=np.zeros((E, T), dtype=np.float32),
    )


def reward_fn(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
    return -(np.linalg.norm(achieved - desired, axis=-1) > THRESHOLD).astype(np.float32)


def test_future_probability_for_k_4():
    assert future_probability(4) == pytest.approx(0.8)
    assert future_probability(0) == 0.0


def test_relabelled_goals_are_later_achieved_goals_of_the_same_episode():
    batch = sample_her_transitions(coded_episodes(), 5000, 0.8, reward_fn, np.random.default_rng(0))
    episode, step = batch.obs[:, 0], batch.obs[:, 1]
    np.testing.assert_array_equal(batch.next_obs[:, :2], np.stack([episode, step + 1], axis=-1))
    np.testing.assert_array_equal(batch.action, np.stack([episode, step], axis=-1))
    relabelled = batch.goal[:, 0] != 100.0
    assert relabelled.mean() == pytest.approx(0.8, abs=0.03)
    np.testing.assert_array_equal(batch.goal[relabelled, 0], episode[relabelled])
    assert np.all(batch.goal[relabelled, 1] >= step[relabelled] + 1)
    assert np.all(batch.goal[relabelled, 1] <= T)
    # Every future step t + 1 .. T is reachable, the final state included.
    assert set(np.unique(batch.goal[relabelled, 1] - step[relabelled])) == set(range(1, T + 1))


def test_rewards_are_compute_reward_of_the_next_achieved_goal():
    episodes = coded_episodes()
    batch = sample_her_transitions(episodes, 2000, 0.8, reward_fn, np.random.default_rng(1))
    next_achieved = batch.next_obs[:, :2]
    np.testing.assert_array_equal(batch.reward, reward_fn(next_achieved, batch.goal))
    # With the coded goals a reward of 0 happens exactly when the goal is the very next state.
    success = batch.reward == 0.0
    np.testing.assert_array_equal(success, batch.goal[:, 1] == batch.obs[:, 1] + 1)
    assert 0 < success.mean() < 1


def test_no_relabelling_without_her():
    batch = sample_her_transitions(coded_episodes(), 500, 0.0, reward_fn, np.random.default_rng(2))
    assert np.all(batch.goal == 100.0)
    assert np.all(batch.reward == -1.0)


def test_sampling_is_a_pure_function_of_the_generator():
    first = sample_her_transitions(coded_episodes(), 64, 0.8, reward_fn, np.random.default_rng(3))
    second = sample_her_transitions(coded_episodes(), 64, 0.8, reward_fn, np.random.default_rng(3))
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


def test_indices_mark_unrelabelled_transitions():
    indices = sample_her_indices(E, T, 1000, 0.5, np.random.default_rng(4))
    kept = indices.goal_step < 0
    assert np.all(indices.goal_step[kept] == -1)
    assert np.all(indices.goal_step[~kept] > indices.step[~kept])
    assert 0.4 < kept.mean() < 0.6


def test_a_reward_fn_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match="compute_reward returned shape"):
        sample_her_transitions(coded_episodes(), 8, 0.8, lambda a, d: np.zeros(1), np.random.default_rng(0))


def test_n_step_rows_sum_their_discounted_rewards_and_bootstrap_after_them():
    gamma, n = 0.5, 3
    batch = sample_her_transitions(coded_episodes(), 3000, 0.8, reward_fn, np.random.default_rng(5), n, gamma)
    episode, step = batch.obs[:, 0].astype(int), batch.obs[:, 1].astype(int)
    np.testing.assert_array_equal(batch.steps, np.minimum(n, T - step))  # fewer near the episode's end
    np.testing.assert_array_equal(batch.next_obs[:, :2], np.stack([episode, step + batch.steps], axis=-1))
    expected = np.zeros(len(step))
    for k in range(n):
        reached = np.stack([episode, np.minimum(step + k + 1, T)], axis=-1).astype(np.float32)
        expected += np.where(k < batch.steps, gamma**k * reward_fn(reached, batch.goal), 0.0)
    np.testing.assert_allclose(batch.reward, expected, rtol=1e-6)
    # A goal reached on the way is a 0 among the -1s: e.g. reached at the second step, -1 + 0 + -0.25.
    second = (batch.goal[:, 1] == step + 2) & (batch.steps == 3)
    assert second.any() and np.all(batch.reward[second] == -1.25)
    assert set(np.unique(batch.steps)) == {1, 2, 3}


def test_one_step_rows_are_the_plain_ones():
    plain = sample_her_transitions(coded_episodes(), 64, 0.8, reward_fn, np.random.default_rng(6))
    one = sample_her_transitions(coded_episodes(), 64, 0.8, reward_fn, np.random.default_rng(6), 1, 0.5)
    assert plain.steps is None and one.steps is None
    for a, b in zip(plain[:-1], one[:-1], strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="n_step must be at least 1"):
        sample_her_transitions(coded_episodes(), 8, 0.8, reward_fn, np.random.default_rng(0), 0)


def test_concatenated_batches_keep_their_steps():
    from dynacloth.replay.her import concatenate_transitions

    one = sample_her_transitions(coded_episodes(), 5, 0.8, reward_fn, np.random.default_rng(7))
    three = sample_her_transitions(coded_episodes(), 4, 0.8, reward_fn, np.random.default_rng(7), 3, 0.9)
    assert concatenate_transitions(one, one).steps is None
    both = concatenate_transitions(three, one)
    assert len(both.reward) == 9 and list(both.steps[4:]) == [1] * 5
    np.testing.assert_array_equal(both.steps[:4], three.steps)
