import argparse
import math
import types

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.training.evaluate import evaluate, video_fps, wilson_interval
from dynacloth.training.train import train
from tests.toy_goal_env import HORIZON, PointReachEnv, register_toy_env, tiny_config


def test_wilson_interval_known_values():
    low, high = wilson_interval(8, 10)
    assert (low, high) == (pytest.approx(0.4902, abs=1e-4), pytest.approx(0.9433, abs=1e-4))
    assert wilson_interval(0, 20)[0] == 0.0
    assert wilson_interval(20, 20)[1] == pytest.approx(1.0)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    low, high = wilson_interval(50, 100)
    assert (low, high) == (pytest.approx(0.4038, abs=1e-4), pytest.approx(0.5962, abs=1e-4))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("run")
    train(register_toy_env(), tiny_config(n_epochs=2), directory, progress_bar=False)
    return directory


def test_evaluate_reports_success_with_an_interval(run_dir):
    result = evaluate(run_dir, episodes=30)
    assert result.policy_file.name == "best_policy.pt"
    assert result.episodes == 30 and result.video_path is None
    assert result.ci_low <= result.success_rate <= result.ci_high
    assert evaluate(run_dir, episodes=30) == result
    assert evaluate(run_dir, episodes=30, policy="last").policy_file.name == "last_policy.pt"


def test_video_of_a_renderable_env(run_dir, tmp_path):
    import imageio.v2 as imageio

    result = evaluate(run_dir, episodes=2, video_path=tmp_path / "out.mp4", video_episodes=1)
    assert result.video_path == tmp_path / "out.mp4"
    # The reset state, every 2nd step and the last one (as the demonstration videos).
    assert len(imageio.mimread(result.video_path)) == 1 + math.ceil(HORIZON / 2)
    assert imageio.get_reader(result.video_path).get_meta_data()["fps"] == pytest.approx(10 / 2)
    every = evaluate(run_dir, episodes=1, video_path=tmp_path / "every.mp4", frame_every=1)
    assert len(imageio.mimread(every.video_path)) == HORIZON + 1


def test_video_fps_is_frames_per_simulated_second():
    # A cloth env: a 20 ms control step, a frame every 2nd step -> 25 fps, whatever render_fps says.
    physics = types.SimpleNamespace(control_dt=0.02)
    cloth = types.SimpleNamespace(world_config=types.SimpleNamespace(physics=physics))
    env = types.SimpleNamespace(unwrapped=cloth, metadata={"render_fps": 99})
    assert video_fps(env, frame_every=2) == pytest.approx(1 / (0.02 * 2)) == pytest.approx(25.0)
    assert video_fps(env, frame_every=1) == pytest.approx(50.0)
    # Gymnasium's MuJoCo envs have dt; other envs fall back to render_fps frames per step.
    timed = types.SimpleNamespace(unwrapped=types.SimpleNamespace(dt=0.05), metadata={})
    assert video_fps(timed, frame_every=2) == pytest.approx(10.0)
    assert video_fps(gym.make(register_toy_env()), frame_every=2) == pytest.approx(5.0)


def test_video_fps_of_the_real_cloth_env():
    from dynacloth.envs import task_entry

    env = gym.make(task_entry("diagonal-fold").env_id)
    try:
        control_dt = env.unwrapped.world_config.physics.control_dt
        assert video_fps(env, frame_every=2) == pytest.approx(1 / (control_dt * 2))
    finally:
        env.close()


class BlindEnv(PointReachEnv):
    metadata = {"render_modes": []}

    def __init__(self, step_size: float = 0.2, threshold: float = 0.15) -> None:
        super().__init__(step_size, threshold)


@pytest.mark.filterwarnings("ignore:.*render_mode='rgb_array' that is not in the possible")
def test_an_env_that_cannot_render_gives_a_warning_and_no_video(tmp_path):
    env_id = "dynacloth-test/BlindPointReach-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=BlindEnv, max_episode_steps=HORIZON)
    train(env_id, tiny_config(n_cycles=1), tmp_path / "run", progress_bar=False)
    with pytest.warns(UserWarning, match="no video"):
        result = evaluate(tmp_path / "run", episodes=2, video_path=tmp_path / "out.mp4")
    assert result.video_path is None and not (tmp_path / "out.mp4").exists()
    assert np.isfinite(result.success_rate)


def test_bad_requests(tmp_path, run_dir):
    with pytest.raises(FileNotFoundError, match="holds no best_policy.pt"):
        evaluate(tmp_path, episodes=5)
    with pytest.raises(FileNotFoundError, match="no such run folder: .*does-not-exist"):
        evaluate(tmp_path / "does-not-exist", episodes=5)
    with pytest.raises(ValueError, match="frame_every"):
        evaluate(run_dir, episodes=5, frame_every=0)
    with pytest.raises(ValueError, match="episodes"):
        evaluate(run_dir, episodes=0)
    with pytest.raises(ValueError, match="policy"):
        evaluate(run_dir, episodes=5, policy="worst")


def test_episodes_side_by_side_score_as_one_at_a_time(run_dir, tmp_path):
    alone = evaluate(run_dir, episodes=9, n_envs=1)
    assert evaluate(run_dir, episodes=9, n_envs=4) == alone
    # A recorded episode is played alone on the rendering env, the rest side by side.
    recorded = evaluate(run_dir, episodes=9, n_envs=4, video_path=tmp_path / "v.mp4", video_episodes=2)
    assert recorded.success_rate == alone.success_rate
    with pytest.raises(ValueError, match="n_envs"):
        evaluate(run_dir, episodes=2, n_envs=0)


def test_a_cloth_video_can_be_rendered_smaller() -> None:
    from dynacloth.training.commands import _video_size
    from dynacloth.training.evaluate import _make_env

    env, frames = _make_env("dynacloth/DiagonalFold-v1", {}, True, video_size=(160, 120))
    try:
        assert frames == [] and env.render().shape == (120, 160, 3)
    finally:
        env.close()
    assert _video_size("320x240") == (320, 240)
    with pytest.raises(argparse.ArgumentTypeError, match="WIDTHxHEIGHT"):
        _video_size("320")


def test_action_noise_is_reproducible_and_independent_of_envs(run_dir):
    clean = evaluate(run_dir, episodes=30)
    noisy = evaluate(run_dir, episodes=30, n_envs=1, action_noise=0.5)
    assert (clean.action_noise, noisy.action_noise) == (0.0, 0.5)
    assert evaluate(run_dir, episodes=30, n_envs=3, action_noise=0.5) == noisy
    # Noise this large turns most actions into the bounds' +-1: the policy barely steers.
    assert evaluate(run_dir, episodes=30, action_noise=5.0).success_rate < clean.success_rate
    with pytest.raises(ValueError, match="action_noise"):
        evaluate(run_dir, episodes=2, action_noise=-1.0)
