import numpy as np
import pytest

from dynacloth.replay.demos import METADATA_KEY, load_demos, read_demo_metadata, save_demos
from dynacloth.replay.episode import EPISODE_KEYS, EpisodeBatch

E, T = 3, 4


def demo_batch() -> EpisodeBatch:
    rng = np.random.default_rng(0)
    return EpisodeBatch(
        obs=rng.normal(size=(E, T + 1, 5)),
        achieved_goal=rng.normal(size=(E, T + 1, 3)),
        desired_goal=rng.normal(size=(E, T, 3)),
        action=rng.uniform(-1, 1, size=(E, T, 2)),
        is_success=np.zeros((E, T), dtype=bool),
    )


def write(path, **arrays):
    np.savez(path, **arrays)
    return path


def test_round_trip_gives_float32_arrays(tmp_path):
    batch = demo_batch()
    loaded = load_demos(save_demos(tmp_path / "demos.npz", batch))
    for original, restored in zip(batch, loaded, strict=True):
        assert restored.dtype == np.float32
        np.testing.assert_allclose(restored, original, rtol=1e-6)
    assert (loaded.n_episodes, loaded.horizon) == (E, T)


def test_truncated_file(tmp_path):
    path = save_demos(tmp_path / "demos.npz", demo_batch())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        load_demos(path)


def test_missing_file_and_missing_key(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_demos(tmp_path / "nope.npz")
    arrays = dict(zip(EPISODE_KEYS, demo_batch(), strict=True))
    del arrays["action"]
    with pytest.raises(ValueError, match=r"missing arrays \['action'\]"):
        load_demos(write(tmp_path / "demos.npz", **arrays))


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("obs", np.zeros((E, T, 5)), "'obs' has shape"),
        ("desired_goal", np.zeros((E - 1, T, 3)), "'desired_goal' has shape"),
        ("achieved_goal", np.zeros((E, T + 1, 2)), "goal size"),
        ("is_success", np.zeros((E, T, 1)), "'is_success' must have 2 dimensions"),
        ("action", np.full((E, T, 2), "a"), "must be numeric"),
        ("action", np.zeros((0, T, 2)), "at least one episode"),
        ("is_success", np.full((E, T), 0.5), "only 0 and 1"),
    ],
)
def test_mismatched_arrays(tmp_path, key, value, message):
    arrays = dict(zip(EPISODE_KEYS, demo_batch(), strict=True))
    arrays[key] = value
    with pytest.raises(ValueError, match=message):
        load_demos(write(tmp_path / "demos.npz", **arrays))


def test_nan_values(tmp_path):
    arrays = dict(zip(EPISODE_KEYS, demo_batch(), strict=True))
    arrays["action"][1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="'action' contains NaN"):
        load_demos(write(tmp_path / "demos.npz", **arrays))


def test_metadata_round_trip_and_files_without_it(tmp_path):
    metadata = {"env_id": "dynacloth/DiagonalFold-v0", "env_kwargs": {"observed_points": 8}, "seed": 3}
    path = save_demos(tmp_path / "demos.npz", demo_batch(), metadata=metadata)
    assert read_demo_metadata(path) == metadata
    assert load_demos(path).n_episodes == E  # the extra key is ignored by the loader
    with np.load(path, allow_pickle=False) as archive:
        assert archive[METADATA_KEY].dtype.kind == "U"
    assert read_demo_metadata(save_demos(tmp_path / "plain.npz", demo_batch())) == {}


def test_metadata_that_is_not_json_is_refused(tmp_path):
    with pytest.raises(ValueError, match="metadata: must be JSON-serialisable"):
        save_demos(tmp_path / "demos.npz", demo_batch(), metadata={"noise": float("nan")})
    with pytest.raises(ValueError, match="metadata: must be JSON-serialisable"):
        save_demos(tmp_path / "demos.npz", demo_batch(), metadata={"array": np.zeros(2)})
    assert not (tmp_path / "demos.npz").exists()
    arrays = dict(zip(EPISODE_KEYS, demo_batch(), strict=True))
    bad = write(tmp_path / "bad.npz", **arrays, metadata=np.array(["{not json"]))
    with pytest.raises(ValueError, match="'metadata' is not valid JSON"):
        read_demo_metadata(bad)
    listed = write(tmp_path / "list.npz", **arrays, metadata=np.array(["[1, 2]"]))
    with pytest.raises(ValueError, match="must hold a JSON object"):
        read_demo_metadata(listed)
    numbers = write(tmp_path / "numbers.npz", **arrays, metadata=np.zeros(3))
    with pytest.raises(ValueError, match="1-element string array"):
        read_demo_metadata(numbers)
    path = save_demos(tmp_path / "demos.npz", demo_batch(), metadata={"seed": 0})
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="truncated or corrupt"):
        read_demo_metadata(path)
