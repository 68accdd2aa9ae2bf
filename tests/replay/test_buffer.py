import numpy as np
import pytest

from dynacloth.replay.buffer import EpisodeReplayBuffer
from dynacloth.replay.episode import EpisodeBatch

T = 5


def episodes(first_id: int, n: int) -> EpisodeBatch:
    """n episodes whose every entry holds the episode's id."""
    ids = np.arange(first_id, first_id + n, dtype=np.float32)[:, None, None]
    return EpisodeBatch(
        obs=np.broadcast_to(ids, (n, T + 1, 3)).copy(),
        achieved_goal=np.broadcast_to(ids, (n, T + 1, 2)).copy(),
        desired_goal=np.broadcast_to(ids, (n, T, 2)).copy(),
        action=np.broadcast_to(ids, (n, T, 1)).copy(),
        is_success=np.zeros((n, T), dtype=np.float32),
    )


def zero_reward(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
    return np.zeros(len(achieved), dtype=np.float32)


def test_capacity_is_counted_in_transitions_and_whole_episodes_are_kept():
    buffer = EpisodeReplayBuffer(capacity_transitions=23, horizon=T)
    assert buffer.max_episodes == 4
    buffer.store(episodes(0, 3))
    assert (buffer.n_episodes, buffer.n_transitions) == (3, 15)


def test_oldest_episodes_are_overwritten_first():
    buffer = EpisodeReplayBuffer(capacity_transitions=4 * T, horizon=T)
    buffer.store(episodes(0, 3))
    buffer.store(episodes(3, 3))
    assert buffer.n_episodes == 4
    assert sorted(buffer.episodes().obs[:, 0, 0]) == [2, 3, 4, 5]


def test_samples_come_from_stored_episodes():
    buffer = EpisodeReplayBuffer(capacity_transitions=100, horizon=T)
    buffer.store(episodes(7, 2))
    batch = buffer.sample(50, 0.8, zero_reward, np.random.default_rng(0))
    assert set(np.unique(batch.obs)) <= {7.0, 8.0}
    np.testing.assert_array_equal(batch.obs[:, 0], batch.action[:, 0])


def test_state_dict_round_trip():
    buffer = EpisodeReplayBuffer(capacity_transitions=4 * T, horizon=T)
    buffer.store(episodes(0, 5))
    copy = EpisodeReplayBuffer(capacity_transitions=4 * T, horizon=T)
    copy.load_state_dict(buffer.state_dict())
    for a, b in zip(buffer.episodes(), copy.episodes(), strict=True):
        np.testing.assert_array_equal(a, b)
    buffer.store(episodes(9, 1))
    copy.store(episodes(9, 1))
    for a, b in zip(buffer.episodes(), copy.episodes(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_mismatched_episodes_are_refused():
    buffer = EpisodeReplayBuffer(capacity_transitions=100, horizon=T)
    buffer.store(episodes(0, 1))
    wider = episodes(0, 1)._replace(obs=np.zeros((1, T + 1, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="'obs'"):
        buffer.store(wider)
    with pytest.raises(ValueError, match="horizon"):
        EpisodeReplayBuffer(capacity_transitions=100, horizon=T + 1).store(episodes(0, 1))
    with pytest.raises(ValueError, match="holds no episode"):
        EpisodeReplayBuffer(capacity_transitions=T - 1, horizon=T)
    with pytest.raises(ValueError, match="empty"):
        EpisodeReplayBuffer(capacity_transitions=100, horizon=T).episodes()
