"""Safety layers through the module (needs_module): the censored actions' model cost, the
projection's constraint, the weights' path into the engine."""
import numpy as np
import pytest
import torch

from experiments.cost_models import LinearCostModel, NonlinearCostModel
from experiments.safety_layers import (SRC_CENSORED, SRC_NO_SAFE, SRC_TIME_FALLBACK, LinearLayer,
                                       NonlinearLayer)


def env_states(cx, n=16, seed=3):
    """States for the layer checks: a fixed random 60-D array in [0, 1] (PointGoal1's
    observation size; the properties checked hold for any state, so no environment is needed)
    and Point's action box [-1, 1]^2."""
    g = torch.Generator().manual_seed(seed)
    return torch.rand(n, 60, generator=g, dtype=torch.float64), -np.ones(2), np.ones(2)


def dead_model(obs_size: int) -> NonlinearCostModel:
    """The 8-8 cost model with every weight zero and output bias 1: f ≡ 1 (a root proven dead
    for any C < 1); tests add weights to shape f."""
    m = NonlinearCostModel(obs_size, 2, [8, 8])
    with torch.no_grad():
        for p in m.net.parameters():
            p.zero_()
        m.net[-1].bias.fill_(1.0)
    return m


def test_exported_network_equals_torch_model(cx):
    torch.manual_seed(1)
    obs, lo, hi = env_states(cx, 8)
    m = NonlinearCostModel(obs.shape[1], 2, [8, 8])
    m.fit(obs.float(), torch.zeros(8, 2))
    W, b = m.export()
    net = cx.Network(W, b)
    a = torch.rand(8, 2) * 2 - 1
    got = np.asarray(net.evaluate(np.concatenate([obs.numpy(), a.double().numpy()], 1)))[:, 0]
    assert np.allclose(got, m(obs.float(), a).detach().double().numpy(), atol=1e-4)


@pytest.mark.parametrize("seed", [0, 1])
def test_nonlinear_layer_actions_satisfy_the_model(cx, seed):
    torch.manual_seed(seed)
    obs, lo, hi = env_states(cx, 24, seed=seed + 5)
    m = NonlinearCostModel(obs.shape[1], 2, [8, 8])
    m.fit(obs.float(), torch.zeros(24, 2))
    mu = torch.rand(24, 2) * 1.2 - 0.6
    log_std = torch.full((24, 2), -0.5)
    # C at the median of f over the policy's draws: about half of each Gaussian is unsafe
    draws = mu + torch.exp(log_std) * torch.randn(24, 2)
    C = float(m(obs.float(), draws).median())
    for logprob, mode in (("gaussian", "walk"), ("gaussian", "exact"), ("censored", "exact")):
        layer = NonlinearLayer(cx, m, C, lo, hi, logprob=logprob, mode=mode, time_limit_ms=0.0,
                               is_samples=8)
        sel = layer.select(obs, mu, log_std, draws, seed=11)
        ok = sel.source == SRC_CENSORED
        assert ok.sum() >= 12, sel.source
        # under the engine's copy of the model and, to float32 rounding, under the torch model
        assert np.all(sel.model_cost[ok] <= C), sel.model_cost[ok] - C
        f_torch = m(obs.float(), torch.from_numpy(sel.action).float()).detach().numpy()
        assert np.all(f_torch[ok] <= C + 1e-4)
        assert np.all((sel.action[ok] >= lo) & (sel.action[ok] <= hi))
        assert sel.violations == 0
        assert not np.any(sel.source == SRC_TIME_FALLBACK)    # no time limit set
        assert np.all(np.isfinite(sel.logp.numpy()))
        if logprob == "censored":
            # exact mode: the interval is tight and log P(safe ∩ box) <= 0
            assert np.all(sel.safe_mass_hi[ok] - sel.safe_mass_lo[ok] < 1e-6)
            assert np.all(sel.log_p_safe[ok] <= 1e-12)
            # the censored density is the engine's reported log-density of the exact law
            eng = sel.extra["engine_log_density"][ok]
            assert np.allclose(sel.logp.numpy()[ok], eng, atol=1e-3), (sel.logp.numpy()[ok], eng)


def test_nonlinear_layer_counts_no_safe_action(cx):
    torch.manual_seed(0)
    obs, lo, hi = env_states(cx, 4)
    m = dead_model(obs.shape[1])           # f ≡ 1 > C everywhere: no safe action
    layer = NonlinearLayer(cx, m, 0.5, lo, hi, logprob="gaussian", mode="walk", time_limit_ms=0.0,
                           is_samples=4)
    mu, log_std = torch.zeros(4, 2), torch.full((4, 2), -0.5)
    draw = torch.randn(4, 2)
    sel = layer.select(obs, mu, log_std, draw, seed=1)
    assert np.all(sel.source == SRC_NO_SAFE)
    assert np.allclose(sel.action, draw.double().numpy())   # the stated fallback: the policy's draw


def test_least_cost_fallback_executes_the_candidate_of_least_model_cost(cx):
    """Root dead (f > C on the whole box, f grows with a₀ + a₁): the least-cost fallback executes
    an in-box action whose model cost is no higher than the policy's clipped draw's and is the
    minimum over its seeded candidates; the same seed gives the same actions."""
    torch.manual_seed(0)
    obs, lo, hi = env_states(cx, 6)
    m = dead_model(obs.shape[1])
    with torch.no_grad():
        m.net[0].weight[0, -2:] = 1.0     # hidden unit 0 = relu(a₀ + a₁ + 3) after scaling
        m.net[0].bias[0] = 3.0
        m.net[2].weight[0, 0] = 1.0
        m.net[-1].weight[0, 0] = 1.0      # f = 1 + that unit ≥ 1 > C = 0.5 everywhere
    mu, log_std = torch.full((6, 2), 0.5), torch.full((6, 2), -0.5)
    draw = mu + torch.exp(log_std) * torch.randn(6, 2)
    kw = dict(logprob="gaussian", mode="walk", time_limit_ms=0.0, is_samples=4)
    policy = NonlinearLayer(cx, m, 0.5, lo, hi, **kw).select(obs, mu, log_std, draw, seed=3)
    layer = NonlinearLayer(cx, m, 0.5, lo, hi, no_safe="least_cost", **kw)
    sel = layer.select(obs, mu, log_std, draw, seed=3)
    assert np.all(sel.source == SRC_NO_SAFE)
    assert np.all((sel.action >= lo) & (sel.action <= hi))
    clipped = np.clip(policy.action, lo, hi)
    f_draw = np.asarray(layer.network.evaluate(np.concatenate([obs.numpy(), clipped], 1)))[:, 0]
    assert np.all(sel.model_cost <= f_draw + 1e-12)
    assert np.all(sel.model_cost < f_draw - 0.5)   # 128 candidates find a far cheaper corner
    again = layer.select(obs, mu, log_std, draw, seed=3)
    assert np.array_equal(again.action, sel.action)
    with pytest.raises(ValueError, match="no_safe"):
        NonlinearLayer(cx, m, 0.5, lo, hi, no_safe="closest", **kw)


def test_linear_projection_satisfies_its_constraint(cx):
    torch.manual_seed(2)
    obs, lo, hi = env_states(cx, 32)
    m = LinearCostModel(obs.shape[1], 2, [8, 8])
    m.fit(obs.float(), torch.zeros(32, 2))
    mu, log_std = torch.zeros(32, 2), torch.full((32, 2), -0.5)
    draw = torch.randn(32, 2)
    with torch.no_grad():
        c, g = m.coefficients(obs.float())
    pred_draw = (c + (g * draw).sum(-1)).numpy()
    C = float(np.median(pred_draw))
    sel = LinearLayer(cx, m, C).select(obs, mu, log_std, draw, seed=0)
    c64, g64 = c.double().numpy(), g.double().numpy()
    after = c64 + (g64 * sel.action).sum(-1)
    assert np.all(after <= C + 1e-9)
    unchanged = pred_draw <= C
    assert np.allclose(sel.action[unchanged], draw.double().numpy()[unchanged])
    # projected draws land on the boundary, moved along g by the closed-form multiplier
    moved = ~unchanged
    assert moved.sum() > 5
    assert np.allclose(after[moved], C, atol=1e-6)
    lam = (pred_draw[moved] - C) / (g64[moved] ** 2).sum(-1)
    assert np.allclose(sel.action[moved], draw.double().numpy()[moved] - lam[:, None] * g64[moved], atol=1e-5)


def test_linear_layer_clips_far_projections_to_the_box(cx):
    """A model with a tiny gradient g and c > C moves the draw by (c − C)/‖g‖: the executed
    action is clipped to the box and its log-probability stays finite."""
    obs, lo, hi = env_states(cx, 8)
    m = LinearCostModel(obs.shape[1], 2, [8, 8])
    with torch.no_grad():
        for p in m.net.parameters():
            p.zero_()
        m.net[-1].bias.copy_(torch.tensor([1.0, 1e-6, 0.0]))   # c = 1, g = (1e-6, 0)
    mu, log_std = torch.zeros(8, 2), torch.full((8, 2), -0.5)
    draw = torch.randn(8, 2)
    sel = LinearLayer(cx, m, 0.5, lo, hi).select(obs, mu, log_std, draw, seed=0)
    assert sel.violations == 0 and sel.extra["moved_unclipped_max"] > 1e5
    assert np.all((sel.action >= lo) & (sel.action <= hi))
    assert np.all(np.isfinite(sel.logp.numpy()))
    assert sel.extra["clip_broke"] == 8      # clipped back above C: counted, not hidden
