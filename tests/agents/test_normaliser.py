import numpy as np
import torch

from dynacloth.agents.normaliser import RunningNormaliser


def test_statistics_match_numpy_over_all_updates():
    rng = np.random.default_rng(0)
    chunks = [rng.normal(loc=[3.0, -2.0, 0.0], scale=[0.5, 4.0, 1.0], size=(n, 3)) for n in (7, 100, 33)]
    norm = RunningNormaliser(3, eps=0.01, clip=5.0, clip_raw=200.0)
    for chunk in chunks:
        norm.update(chunk)
    everything = np.concatenate(chunks)
    np.testing.assert_allclose(norm.mean.numpy(), everything.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(norm.std.numpy(), everything.std(axis=0), rtol=1e-4)
    assert norm.count.item() == len(everything)
    normalised = norm(torch.as_tensor(everything, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(normalised.mean(axis=0), 0.0, atol=1e-4)
    np.testing.assert_allclose(normalised.std(axis=0), 1.0, atol=1e-3)


def test_leading_axes_are_flattened():
    norm = RunningNormaliser(2, eps=0.01, clip=5.0, clip_raw=200.0)
    norm.update(np.arange(24, dtype=np.float64).reshape(3, 4, 2))
    assert norm.count.item() == 12


def test_std_floor_and_clipping():
    norm = RunningNormaliser(1, eps=0.01, clip=5.0, clip_raw=200.0)
    norm.update(np.full((10, 1), 3.0))
    assert norm.std.item() == np.float32(0.01)
    values = torch.tensor([[3.0], [3.02], [2.0], [1e6]])
    np.testing.assert_allclose(norm(values).numpy().ravel(), [0.0, 2.0, -5.0, 5.0], atol=1e-4)


def test_raw_values_are_clipped_before_statistics():
    norm = RunningNormaliser(1, eps=0.01, clip=5.0, clip_raw=200.0)
    norm.update(np.array([[1e9], [-1e9]]))
    assert norm.sumsq.item() == 2 * 200.0**2


def test_statistics_are_buffers_in_the_state_dict():
    norm = RunningNormaliser(2, eps=0.01, clip=5.0, clip_raw=200.0)
    norm.update(np.random.default_rng(1).normal(size=(50, 2)))
    state = norm.state_dict()
    assert set(state) == {"sum", "sumsq", "count", "mean", "std"}
    assert list(norm.parameters()) == []
    copy = RunningNormaliser(2, eps=0.01, clip=5.0, clip_raw=200.0)
    copy.load_state_dict(state)
    x = torch.randn(5, 2)
    torch.testing.assert_close(copy(x), norm(x))
