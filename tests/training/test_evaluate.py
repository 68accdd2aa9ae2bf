import gymnasium as gym
import numpy as np
import pytest

from dynacloth.training.evaluate import evaluate, wilson_interval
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
    result = evaluate(run_dir, episodes=2, video_path=tmp_path / "out.mp4", video_episodes=1)
    assert result.video_path == tmp_path / "out.mp4"
    import imageio.v2 as imageio

    assert len(imageio.mimread(result.video_path)) == HORIZON + 1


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
    with pytest.raises(ValueError, match="episodes"):
        evaluate(run_dir, episodes=0)
    with pytest.raises(ValueError, match="policy"):
        evaluate(run_dir, episodes=5, policy="worst")
