"""Recording noisy scripted episodes in the agent's episode-major format."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.demos import motions
from dynacloth.demos.recording import record_episodes
from dynacloth.replay.demos import load_demos, save_demos


def test_recorded_episodes_are_successful_reproducible_and_round_trip(tmp_path) -> None:
    env = gym.make("dynacloth/DiagonalFold-v0")
    batch, tries = record_episodes(env, lambda rng: motions.diagonal_carry(), n_episodes=2, seed=3)
    again, _ = record_episodes(env, lambda rng: motions.diagonal_carry(), n_episodes=2, seed=3)
    assert tries >= 2
    assert batch.obs.shape == (2, 201, 55) and batch.action.shape == (2, 200, 4)
    assert batch.desired_goal.shape == (2, 200, 3) and batch.achieved_goal.shape == (2, 201, 3)
    assert np.all(batch.is_success[:, -1] == 1.0)
    for key in batch._fields:
        np.testing.assert_array_equal(getattr(batch, key), getattr(again, key))
    # The noise really is there: actions differ from the noiseless script's.
    clean, _ = record_episodes(
        env, lambda rng: motions.diagonal_carry(), n_episodes=1, seed=3, action_noise=0.0
    )
    assert not np.allclose(clean.action[0], batch.action[0])
    loaded = load_demos(save_demos(tmp_path / "demos.npz", batch))
    for key in batch._fields:
        np.testing.assert_allclose(getattr(loaded, key), getattr(batch, key))


def test_recording_gives_up_with_a_clear_error() -> None:
    env = gym.make("dynacloth/SidewaysFold-v0")
    with pytest.raises(RuntimeError, match="successful episodes in 1 tries"):
        record_episodes(env, lambda rng: motions.sideways_quasi_static(), n_episodes=1, seed=0, max_tries=1)


def test_a_recording_made_in_parts_is_the_recording_made_at_once() -> None:
    from dynacloth.demos.demonstrators import scripted_demonstrator

    env = gym.make("dynacloth/DiagonalFold-v0")
    # A randomised demonstrator draws each episode's motion from the generator, as Table 1's do.
    make_motion = scripted_demonstrator("dynacloth/DiagonalFold-v0", "speed+trajectory")
    whole, _ = record_episodes(env, make_motion, n_episodes=3, seed=7, only_successful=False)
    rng = np.random.default_rng(7)
    first, _ = record_episodes(env, make_motion, 2, seed=7, only_successful=False, rng=rng)
    rest, _ = record_episodes(env, make_motion, 1, seed=7, only_successful=False, rng=rng, first_try=2)
    for key in whole._fields:
        parts = np.concatenate([getattr(first, key), getattr(rest, key)])
        np.testing.assert_array_equal(parts, getattr(whole, key))
