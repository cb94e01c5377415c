import math

import torch

from experiments.config import load_config
from experiments.ppo import Batch, Lagrange, PPOAgent, gae, gaussian_logp


def gae_reference(r, v, nv, d, gamma, lam):
    """Advantages as the explicit sum Σ_l (γλ)^l δ_{t+l}, stopping after an episode's end."""
    T, N = r.shape
    delta = r + gamma * nv - v
    adv = torch.zeros(T, N, dtype=torch.float64)
    for i in range(N):
        for t in range(T):
            acc, w = 0.0, 1.0
            for k in range(t, T):
                acc += w * float(delta[k, i])
                if d[k, i]:
                    break
                w *= gamma * lam
            adv[t, i] = acc
    return adv


def test_gae_matches_explicit_sum():
    g = torch.Generator().manual_seed(1)
    T, N = 40, 3
    r, v, nv = (torch.randn(T, N, generator=g, dtype=torch.float64) for _ in range(3))
    d = (torch.rand(T, N, generator=g) < 0.1).float()
    adv, ret = gae(r, v, nv, d, 0.99, 0.95)
    ref = gae_reference(r, v, nv, d, 0.99, 0.95)
    assert torch.allclose(adv.double(), ref, atol=1e-5)
    assert torch.allclose(ret.double(), ref + v, atol=1e-5)


def test_gaussian_logp_matches_torch_distributions():
    g = torch.Generator().manual_seed(2)
    mu, a = torch.randn(7, 2, generator=g), torch.randn(7, 2, generator=g)
    log_std = torch.tensor([-0.5, 0.3])
    ref = torch.distributions.Normal(mu, torch.exp(log_std)).log_prob(a).sum(-1)
    assert torch.allclose(gaussian_logp(a, mu, log_std), ref, atol=1e-5)


def _bandit_batch(agent, n, g, target=0.5):
    """Tiny analytic test problem (not an environment): one-step bandit with a constant
    observation and reward −(a − target)², advantage = reward − mean reward."""
    obs = torch.zeros(n, 3)
    mu, log_std = agent.act_dist(obs)
    a = mu + torch.exp(log_std) * torch.randn(n, 1, generator=g)
    rew = -((a - target) ** 2).sum(-1)
    adv = rew - rew.mean()
    return Batch(obs=obs, act=a, logp_old=gaussian_logp(a, mu, log_std), adv=adv, ret=rew)


def test_ppo_moves_policy_towards_the_bandit_optimum():
    torch.manual_seed(0)
    cfg = load_config()["ppo"]
    agent = PPOAgent(3, 1, dict(cfg, lr_decay=False, lr=1e-2), total_epochs=20)
    g = torch.Generator().manual_seed(3)
    for _ in range(20):
        agent.update(_bandit_batch(agent, 512, g), g)
    mu, _ = agent.act_dist(torch.zeros(1, 3))
    assert abs(float(mu) - 0.5) < 0.15, float(mu)


def test_kl_early_stop():
    torch.manual_seed(0)
    cfg = dict(load_config()["ppo"], lr_decay=False, lr=5e-2, update_iters=30)
    g = torch.Generator().manual_seed(4)
    tight = PPOAgent(3, 1, dict(cfg, target_kl=1e-6))
    st = tight.update(_bandit_batch(tight, 256, g), g)
    assert st.stopped_early and st.iters == 1 and st.kl > 1e-6
    torch.manual_seed(0)
    loose = PPOAgent(3, 1, dict(cfg, target_kl=1e9))
    st = loose.update(_bandit_batch(loose, 256, g), g)
    assert not st.stopped_early and st.iters == 30


def test_actor_mask_keeps_fallback_rows_out_of_the_ratio_and_the_kl():
    """A quarter of the rows were executed by a fallback far from the policy (log-density −60
    under the old policy: what the least-cost fallback produces). Unmasked, they dominate the KL
    estimate and the early stop ends the update after one pass; masked, the update runs its
    iterations on the policy's own rows."""
    cfg = dict(load_config()["ppo"], lr_decay=False, lr=3e-4, update_iters=10, target_kl=0.02)
    g = torch.Generator().manual_seed(5)

    def batch(agent):
        b = _bandit_batch(agent, 512, g)
        far = torch.arange(512) % 4 == 0
        b.act = torch.where(far[:, None], b.act + 8.0, b.act)
        b.logp_old = torch.where(far, torch.full_like(b.logp_old, -60.0), b.logp_old)
        return b, far

    torch.manual_seed(0)
    plain = PPOAgent(3, 1, cfg)
    b, far = batch(plain)
    st = plain.update(b, g)
    assert st.stopped_early and st.iters == 1
    torch.manual_seed(0)
    masked = PPOAgent(3, 1, cfg)
    b, far = batch(masked)
    b.actor_mask = ~far
    st = masked.update(b, g)
    assert st.iters > 1 and math.isfinite(st.kl) and st.kl < 1.0


def test_lagrange_multiplier_direction_and_floor():
    lag = Lagrange(cost_limit=25.0, init=0.5, lr=0.1)
    lag.update(60.0)
    assert lag.value > 0.5
    for _ in range(200):
        lag.update(0.0)
    assert lag.value == 0.0


def test_censored_logp_ratio_is_one_at_old_policy_and_matches_gradient():
    """log π_new − log π_old = 0 at θ = θ_old; ∇ log R̂ = mean over safe draws of ∇ log N."""
    torch.manual_seed(0)
    cfg = load_config()["ppo"]
    agent = PPOAgent(3, 2, cfg)
    B, K = 5, 16
    g = torch.Generator().manual_seed(5)
    obs = torch.randn(B, 3, generator=g)
    mu, log_std = agent.act_dist(obs)
    act = mu + torch.exp(log_std) * torch.randn(B, 2, generator=g)
    draws = mu.unsqueeze(1) + torch.exp(log_std).unsqueeze(1) * torch.randn(B, K, 2, generator=g)
    safe = draws[..., 0] < 0.2      # an arbitrary safe set for the draws
    lp_old = gaussian_logp(draws, mu.unsqueeze(1), log_std.unsqueeze(1))
    log_p_safe = torch.full((B,), math.log(0.3))
    batch = Batch(obs=obs, act=act, logp_old=gaussian_logp(act, mu, log_std) - log_p_safe,
                  adv=torch.zeros(B), ret=torch.zeros(B), censored=torch.ones(B, dtype=torch.bool),
                  is_draws=draws, is_safe=safe, is_logp_old=lp_old, log_p_safe_old=log_p_safe)
    idx = torch.arange(B)
    logp, _ = agent._logp(batch, idx, "censored")
    assert torch.allclose(logp, batch.logp_old, atol=1e-5)
    # gradient of log R̂ w.r.t. log_std equals the safe-draw mean of ∂ log N / ∂ log_std
    agent.actor.zero_grad()
    logp_g, _ = agent._logp(batch, idx, "censored")
    (logp_g.sum()).backward()
    got = agent.actor.log_std.grad.clone()
    agent.actor.zero_grad()
    plain = gaussian_logp(act, *agent.actor(obs)).sum()
    plain.backward()
    g_plain = agent.actor.log_std.grad.clone()
    z2 = ((draws - mu.unsqueeze(1)) * torch.exp(-log_std).unsqueeze(1)) ** 2   # ∂/∂logσ = z² − 1
    per = (z2 - 1.0) * safe.unsqueeze(-1)
    expect = g_plain - (per.sum(1) / safe.sum(1, keepdim=True).clamp(min=1)).sum(0)
    assert torch.allclose(got, expect, atol=1e-4), (got, expect)
