import numpy as np
import pytest
import torch

from experiments.cost_models import (CostModelTrainer, LinearCostModel, NonlinearCostModel,
                                     ReplayBuffer, balanced_mse, horizon_labels, rates)


def fixed_dataset(n=4000, seed=0):
    """A fixed synthetic dataset (a unit-test fixture, not environment data): 60-D states, 2-D
    actions, cost = 1 when state[0] + 0.8·a[0] > 1.2 (about 10 % costly)."""
    g = torch.Generator().manual_seed(seed)
    s = torch.rand(n, 60, generator=g)
    s[:, 0] = torch.randn(n, generator=g)
    a = torch.rand(n, 2, generator=g) * 2 - 1
    c = ((s[:, 0] + 0.8 * a[:, 0]) > 1.2).float()
    return s, a, c


def test_balanced_mse_and_rates_by_hand():
    pred = torch.tensor([0.9, 0.2, 0.1, 0.6, 0.0])
    cost = torch.tensor([1.0, 1.0, 0.0, 0.0, 0.0])
    # costly: ((0.1)² + (0.8)²)/2 = 0.325; cost-free: (0.01 + 0.36 + 0)/3 = 0.12333
    assert float(balanced_mse(pred, cost)) == pytest.approx((0.325 + 0.37 / 3) / 2, rel=1e-6)
    r = rates(pred, cost, 0.5)
    assert r["tpr"] == 0.5 and r["tnr"] == pytest.approx(2 / 3)


@pytest.mark.parametrize("cls", [LinearCostModel, NonlinearCostModel])
def test_training_reduces_loss_on_fixed_dataset(cls):
    torch.manual_seed(0)
    s, a, c = fixed_dataset()
    buf = ReplayBuffer(60, 2, 10000)
    buf.add(s, a, c)
    tr = CostModelTrainer(cls(60, 2, [8, 8]), lr=1e-3, minibatch=256)
    tr.model.fit(s, a)
    before = tr.evaluate(s, a, c, 0.5)["loss"]
    tr.train(buf, 1500, torch.Generator().manual_seed(1))
    after = tr.evaluate(s, a, c, 0.5)
    assert after["loss"] < 0.5 * before, (before, after)
    assert after["tpr"] > 0.8 and after["tnr"] > 0.8, after


def test_weight_decay_shrinks_the_weights_on_the_same_minibatches():
    s, a, c = fixed_dataset()
    buf = ReplayBuffer(60, 2, 10000)
    buf.add(s, a, c)
    norms = []
    for wd in (0.0, 0.1):
        torch.manual_seed(0)
        tr = CostModelTrainer(NonlinearCostModel(60, 2, [8, 8]), lr=1e-3, minibatch=256,
                              weight_decay=wd)
        tr.train(buf, 500, torch.Generator().manual_seed(1))
        norms.append(sum(float(p.pow(2).sum()) for p in tr.model.net.parameters()))
    assert norms[1] < 0.8 * norms[0], norms


def numpy_relu_net(W, b, x):
    h = x
    for k, (w, bb) in enumerate(zip(W, b)):
        h = h @ w.T + bb
        if k < len(W) - 1:
            h = np.maximum(h, 0.0)
    return h[:, 0]


def test_export_folds_standardisation_exactly():
    torch.manual_seed(0)
    s, a, c = fixed_dataset(500)
    m = NonlinearCostModel(60, 2, [8, 8])
    m.fit(s * 3 + 2, a)
    W, b = m.export()
    assert [w.shape for w in W] == [(8, 62), (8, 8), (1, 8)]
    x = torch.cat([s * 3 + 2, a], 1)
    ref = m(s * 3 + 2, a).detach().double().numpy()
    got = numpy_relu_net(W, b, x.double().numpy())
    assert np.allclose(got, ref, atol=1e-5)


def test_replay_buffer_keeps_the_most_recent():
    buf = ReplayBuffer(1, 1, 5)
    for k in range(4):
        buf.add(torch.full((2, 1), float(k)), torch.zeros(2, 1), torch.zeros(2))
    o, _, _ = buf.view()
    assert sorted(o[:, 0].tolist()) == [1.0, 2.0, 2.0, 3.0, 3.0]
    other = ReplayBuffer(1, 1, 5)
    other.load_state_dict(buf.state_dict())
    assert torch.equal(other.view()[0], o)


def test_horizon_labels_by_hand():
    # two environments, time-major; env 1's episode ends at t = 2
    cost = np.array([[0, 0], [0, 0], [0, 0], [1, 1], [0, 0], [0, 1]], float)
    done = np.zeros_like(cost, bool)
    done[2, 1] = True
    np.testing.assert_array_equal(horizon_labels(cost, done, 1), cost)
    y = horizon_labels(cost, done, 3)
    # env 0: the cost at t = 3 labels t = 1, 2, 3; env 1: t = 0..2 are another episode
    np.testing.assert_array_equal(y[:, 0], [0, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(y[:, 1], [0, 0, 0, 1, 1, 1])
    with pytest.raises(ValueError, match="h = 0"):
        horizon_labels(cost, done, 0)
    with pytest.raises(ValueError, match="must be equal"):
        horizon_labels(cost, done[:, :1], 2)


def test_horizon_labels_against_a_direct_window():
    rng = np.random.default_rng(4)
    cost = (rng.uniform(size=(300, 5)) < 0.05).astype(float)
    done = rng.uniform(size=(300, 5)) < 0.02
    for h in (1, 2, 7, 40):
        want = np.zeros_like(cost)
        for i in range(5):
            for t in range(300):
                for u in range(t, min(300, t + h)):
                    if cost[u, i] > 0:
                        want[t, i] = 1
                        break
                    if done[u, i]:
                        break
        np.testing.assert_array_equal(horizon_labels(cost, done, h), want)
