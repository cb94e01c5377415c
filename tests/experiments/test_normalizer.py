import numpy as np
import torch

from experiments.normalizer import RunningNormalizer


def test_running_moments_equal_numpy_over_all_batches():
    g = torch.Generator().manual_seed(0)
    data = [torch.randn(n, 4, generator=g, dtype=torch.float64) * 3 + 1 for n in (1, 7, 50, 3)]
    nz = RunningNormalizer(4, clip=100.0)
    for x in data:
        nz.update(x)
    allx = torch.cat(data).numpy()
    assert nz.count == allx.shape[0]
    assert np.allclose(nz.mean.numpy(), allx.mean(0), atol=1e-12)
    assert np.allclose(nz.std.numpy() ** 2, allx.var(0) + 1e-8, atol=1e-10)
    y = nz(torch.from_numpy(allx)).double().numpy()
    assert np.allclose(y.mean(0), 0.0, atol=1e-5) and np.allclose(y.std(0), 1.0, atol=1e-5)


def test_clip_and_state_roundtrip():
    nz = RunningNormalizer(2, clip=5.0)
    nz.update(torch.tensor([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))
    assert float(nz(torch.tensor([[1e6, -1e6]])).abs().max()) == 5.0
    other = RunningNormalizer(2)
    other.load_state_dict(nz.state_dict())
    x = torch.tensor([[0.3, -0.7]])
    assert torch.equal(other(x), nz(x))
