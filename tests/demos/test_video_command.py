"""``dynacloth demos video``: frame counts, the PNG strip, and the pieces it is made of."""

from __future__ import annotations

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np
import pytest

from dynacloth.cli import main
from dynacloth.demos.episode_log import EpisodeLog, FrameSink
from dynacloth.demos.video import STRIP_GAP, Mp4Writer, StripFrames, strip_image
from tests.toy_goal_env import HORIZON, register_toy_env


def test_video_and_strip_of_a_diagonal_fold(tmp_path, capsys) -> None:
    video, strip = tmp_path / "out" / "diagonal.mp4", tmp_path / "strip.png"
    argv = ["demos", "video", "--task", "diagonal-fold", "--out", str(video), "--frame-every", "50"]
    assert main([*argv, "--strip", str(strip), "--strip-frames", "3", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "episode 0 (seed 0): success" in out and "5 frames at 1 fps" in out
    frames = imageio.mimread(video)
    # 200 steps, every 50th: the reset state and the states after steps 50, 100, 150, 200.
    assert len(frames) == 5 and frames[0].shape == (480, 640, 3)
    image = imageio.imread(strip)
    assert image.shape == (480, 3 * 640 + 2 * STRIP_GAP, 3)
    assert np.all(image[:, 640 : 640 + STRIP_GAP] == 255)
    assert not list(video.parent.glob(".*partial*"))


@pytest.mark.slow
def test_full_video_of_placing_on_the_table(tmp_path, capsys) -> None:
    video, strip = tmp_path / "placing.mp4", tmp_path / "placing.png"
    argv = ["demos", "video", "--task", "place-on-table", "--out", str(video), "--strip", str(strip)]
    assert main([*argv, "--no-progress"]) == 0
    assert "episode 0 (seed 0): success" in capsys.readouterr().out
    reader = imageio.get_reader(video)
    assert reader.get_meta_data()["fps"] == 25
    assert reader.count_frames() == 1 + 500 // 2
    assert imageio.imread(strip).shape == (480, 6 * 640 + 5 * STRIP_GAP, 3)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--task", "napkin", "--out", "x.mp4"], "unknown task 'napkin'; known tasks: diagonal-fold"),
        (["--task", "diagonal-fold", "--out", "x.gif"], "--out: must be a .mp4 file"),
        (["--task", "diagonal-fold", "--out", "x.mp4", "--strip", "s.jpg"], "--strip: must be a .png file"),
        (
            ["--task", "diagonal-fold", "--out", "x.mp4", "--strip-frames", "0"],
            "--strip-frames: must be >= 1",
        ),
        (["--task", "diagonal-fold", "--out", "x.mp4", "--frame-every", "0"], "--frame-every: must be >= 1"),
        (["--task", "diagonal-fold", "--out", "x.mp4", "--episodes", "0"], "episodes: must be an int >= 1"),
        (
            ["--task", "diagonal-fold", "--out", "x.mp4", "--noise", "-1"],
            "noise: must be a finite number >= 0",
        ),
    ],
)
def test_video_bad_arguments_give_one_line_and_exit_code_2(
    tmp_path, monkeypatch, capsys, extra, message
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["demos", "video", *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dynacloth demos video: error: ") and err.count("\n") == 1 and message in err
    assert not list(tmp_path.iterdir())


def test_strip_frames_keeps_evenly_spaced_frames_first_and_last_included() -> None:
    strip = StripFrames(count=4, expected=10)
    for index in range(10):
        strip(np.full((2, 3, 3), index, dtype=np.uint8))
    assert [int(frame[0, 0, 0]) for frame in strip.frames()] == [0, 3, 6, 9]


def test_strip_frames_of_a_stream_that_ends_early_repeat_its_last_frame() -> None:
    strip = StripFrames(count=3, expected=10)
    for index in range(4):
        strip(np.full((2, 3, 3), index, dtype=np.uint8))
    assert [int(frame[0, 0, 0]) for frame in strip.frames()] == [0, 3, 3]
    with pytest.raises(ValueError, match="no frame was rendered"):
        StripFrames(count=2, expected=5).frames()
    with pytest.raises(ValueError, match="count: must be >= 1"):
        StripFrames(count=0, expected=5)


def test_strip_image_puts_frames_side_by_side() -> None:
    frames = [np.full((4, 5, 3), value, dtype=np.uint8) for value in (10, 20)]
    image = strip_image(frames, gap=2)
    assert image.shape == (4, 12, 3)
    assert np.all(image[:, :5] == 10) and np.all(image[:, 5:7] == 255) and np.all(image[:, 7:] == 20)
    with pytest.raises(ValueError, match="same shape"):
        strip_image([frames[0], np.zeros((4, 6, 3), dtype=np.uint8)])


def test_frame_sink_and_episode_log_on_a_toy_env(tmp_path) -> None:
    frames: list[np.ndarray] = []
    ended = []
    env = gym.make(register_toy_env(), render_mode="rgb_array")
    log = EpisodeLog(FrameSink(env, frames.append, every=3), on_episode_end=ended.append)
    for seed in (5, 6):
        log.reset(seed=seed)
        truncated = False
        while not truncated:
            _, _, _, truncated, _ = log.step(np.zeros(2, dtype=np.float32))
    # Per episode: the reset state, every 3rd step of 20, and the last step: 1 + ceil(20 / 3) = 8 frames.
    assert len(frames) == 2 * 8 and frames[0].shape == (64, 64, 3)
    assert [episode.seed for episode in log.episodes] == [5, 6] and ended == log.episodes
    assert all(episode.steps == HORIZON for episode in log.episodes)
    with pytest.raises(ValueError, match="render_mode='rgb_array'"):
        FrameSink(gym.make(register_toy_env()), frames.append)


def test_mp4_writer_leaves_nothing_behind_when_interrupted(tmp_path) -> None:
    path = tmp_path / "clip.mp4"
    with pytest.raises(RuntimeError), Mp4Writer(path, fps=10) as writer:
        writer(np.zeros((64, 64, 3), dtype=np.uint8))
        raise RuntimeError("stop")
    assert not list(tmp_path.iterdir())
    with Mp4Writer(path, fps=10) as writer:
        for _ in range(3):
            writer(np.zeros((64, 64, 3), dtype=np.uint8))
    assert len(imageio.mimread(path)) == 3 and [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]
