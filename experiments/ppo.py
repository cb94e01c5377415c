"""PPO (Schulman et al. 2017) and PPO-Lagrangian on tensors: Gaussian MLP policy with a
state-independent log-std, value (and cost) critics, GAE, the clipped surrogate with a KL early
stop, and the Lagrange multiplier. Nothing here knows the environment: the runner fills a
`Batch` and calls `PPOAgent.update`.

Log-probability of a censored action (docs/design.md §8). `logp_mode = "gaussian"` uses the
untruncated density log N(a; μ, σ) (the authors'). `"censored"` uses the censored density
log N(a; μ, σ) − log P(safe | s): the old policy's log P(safe | s) is the constellation's (from the
safe-mass interval, stored in `logp_old`), and the new policy's is P_old · R̂ with
R̂ = Σ_j s_j N_new(b_j)/N_old(b_j) / Σ_j s_j, a self-normalised importance estimate over K
untruncated draws b_j ~ N_old(·|s) labelled safe (s_j = 1) by the same cost model. R̂ = 1 at
θ = θ_old, and ∇ log R̂ estimates ∇ log P_θ(safe | s) = E_censored[∇ log N_θ], the term the
untruncated density drops.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
from torch import nn

LOG_2PI = math.log(2.0 * math.pi)


def mlp(sizes: list[int], activation: str = "tanh", out_gain: float = 1.0) -> nn.Sequential:
    act = {"tanh": nn.Tanh, "relu": nn.ReLU}[activation]
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        lin = nn.Linear(sizes[i], sizes[i + 1])
        last = i == len(sizes) - 2
        nn.init.orthogonal_(lin.weight, gain=out_gain if last else math.sqrt(2.0))
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if not last:
            layers.append(act())
    return nn.Sequential(*layers)


def gaussian_logp(a: torch.Tensor, mu: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Sum over action dimensions of log N(a; mu, exp(log_std)^2)."""
    z = (a - mu) * torch.exp(-log_std)
    return (-0.5 * z * z - log_std - 0.5 * LOG_2PI).sum(-1)


class GaussianActor(nn.Module):
    def __init__(self, obs_size: int, act_size: int, hidden: list[int], activation: str,
                 log_std_init: float):
        super().__init__()
        self.mu = mlp([obs_size, *hidden, act_size], activation, out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_size,), float(log_std_init)))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.mu(obs), self.log_std.expand(obs.shape[0], -1)


class Critic(nn.Module):
    def __init__(self, obs_size: int, hidden: list[int], activation: str):
        super().__init__()
        self.v = mlp([obs_size, *hidden, 1], activation)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.v(obs).squeeze(-1)


def gae(rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor,
        dones: torch.Tensor, gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimation over a T × N rollout.

    next_values[t] is the value of the state after step t: V(s_{t+1}) within an episode, the
    bootstrap V(final observation) on a time-limit truncation, 0 on termination. dones[t] = 1
    when step t ended an episode (the recursion does not cross it). Returns (advantages,
    returns = advantages + values)."""
    T = rewards.shape[0]
    adv = torch.zeros_like(rewards, dtype=torch.float64)
    last = torch.zeros_like(rewards[0], dtype=torch.float64)
    r, v, nv, d = (x.to(torch.float64) for x in (rewards, values, next_values, dones))
    for t in range(T - 1, -1, -1):
        delta = r[t] + gamma * nv[t] - v[t]
        last = delta + gamma * lam * (1.0 - d[t]) * last
        adv[t] = last
    return adv.to(torch.float32), (adv + v).to(torch.float32)


@dataclass
class Batch:
    """A flattened rollout (B = T·N rows). `obs` is normalised (what the policy saw)."""
    obs: torch.Tensor          # B × obs
    act: torch.Tensor          # B × act, the executed action
    logp_old: torch.Tensor     # B, log-density of `act` under the law it was drawn from
    adv: torch.Tensor          # B
    ret: torch.Tensor          # B
    adv_c: torch.Tensor | None = None
    ret_c: torch.Tensor | None = None
    # censored log-probability (logp_mode = "censored"), see module docstring:
    censored: torch.Tensor | None = None   # B bool: action came from the censored law
    is_draws: torch.Tensor | None = None   # B × K × act untruncated draws from the old policy
    is_safe: torch.Tensor | None = None    # B × K bool, safe under the cost model
    is_logp_old: torch.Tensor | None = None  # B × K, log N_old of the draws
    log_p_safe_old: torch.Tensor | None = None  # B, the constellation's log P_old(safe | s)
    # B bool, rows the actor learns from (None: all). False for actions that no law of the
    # policy drew (the nonlinear layer's least-cost fallback): their density under the policy
    # says nothing of how the policy chose them, and their tiny log-densities dominated the
    # ratio and the KL estimate (measured: the KL early stop hit after one pass every epoch).
    # The critics still learn from every row (they are the trajectory's values).
    actor_mask: torch.Tensor | None = None


@dataclass
class UpdateStats:
    iters: int = 0
    kl: float = 0.0
    loss_pi: float = 0.0
    loss_v: float = 0.0
    loss_vc: float = 0.0
    clip_frac: float = 0.0
    entropy: float = 0.0
    lagrange: float = 0.0
    stopped_early: bool = False
    extra: dict = field(default_factory=dict)


class Lagrange:
    """PPO-Lagrangian multiplier λ ≥ 0 (OmniSafe's Lagrange: Adam on −λ·(J_c − limit))."""

    def __init__(self, cost_limit: float, init: float, lr: float):
        self.cost_limit = cost_limit
        self.raw = nn.Parameter(torch.tensor(float(init)))
        self.opt = torch.optim.Adam([self.raw], lr=lr)

    @property
    def value(self) -> float:
        return float(self.raw.detach().clamp(min=0.0))

    def update(self, mean_ep_cost: float) -> None:
        self.opt.zero_grad()
        loss = -self.raw * (mean_ep_cost - self.cost_limit)
        loss.backward()
        self.opt.step()
        with torch.no_grad():
            self.raw.clamp_(min=0.0)

    def state_dict(self) -> dict:
        return {"raw": self.raw.detach().clone(), "opt": self.opt.state_dict()}

    def load_state_dict(self, d: dict) -> None:
        with torch.no_grad():
            self.raw.copy_(d["raw"])
        self.opt.load_state_dict(d["opt"])


def _masked_mean(x: torch.Tensor, mask: torch.Tensor | None, idx: torch.Tensor) -> torch.Tensor:
    """Mean of x over the rows of idx that `mask` keeps (all rows when mask is None); 0 when the
    minibatch keeps none."""
    if mask is None:
        return x.mean()
    m = mask[idx].to(x.dtype)
    return (x * m).sum() / m.sum().clamp(min=1.0)


class PPOAgent:
    def __init__(self, obs_size: int, act_size: int, cfg: dict, lagrangian: dict | None = None,
                 total_epochs: int = 1):
        self.cfg = cfg
        h, a = cfg["hidden"], cfg["activation"]
        self.actor = GaussianActor(obs_size, act_size, h, a, cfg["log_std_init"])
        self.critic = Critic(obs_size, h, a)
        self.cost_critic = Critic(obs_size, h, a) if lagrangian is not None else None
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg["lr"])
        critic_params = list(self.critic.parameters())
        if self.cost_critic is not None:
            critic_params += list(self.cost_critic.parameters())
        self.v_opt = torch.optim.Adam(critic_params, lr=cfg["critic_lr"])
        self.lagrange = (Lagrange(lagrangian["cost_limit"], lagrangian["lambda_init"],
                                  lagrangian["lambda_lr"]) if lagrangian is not None else None)
        self.total_epochs = total_epochs
        self.epochs_done = 0

    # -- acting -------------------------------------------------------------------------
    @torch.no_grad()
    def act_dist(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, log_std = self.actor(obs)
        # expand() of a parameter keeps requires_grad even under no_grad in torch 1.13
        return mu.detach(), log_std.detach().clone()

    @torch.no_grad()
    def values(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        v = self.critic(obs)
        vc = self.cost_critic(obs) if self.cost_critic is not None else None
        return v, vc

    # -- learning -----------------------------------------------------------------------
    def _logp(self, batch: Batch, idx: torch.Tensor, mode: str) -> tuple[torch.Tensor, torch.Tensor]:
        mu, log_std = self.actor(batch.obs[idx])
        logp = gaussian_logp(batch.act[idx], mu, log_std)
        if mode == "censored" and batch.censored is not None:
            # log π_new = log N_new(a) − log P_old − log R̂; logp_old already holds
            # log N_old(a) − log P_old for censored rows (see module docstring).
            draws, safe, lp_old = batch.is_draws[idx], batch.is_safe[idx], batch.is_logp_old[idx]
            lp_new = gaussian_logp(draws, mu.unsqueeze(1), log_std.unsqueeze(1))
            w = torch.where(safe, lp_new - lp_old, torch.full_like(lp_new, -math.inf))
            n_safe = safe.sum(-1)
            log_r = torch.logsumexp(w, -1) - torch.log(n_safe.clamp(min=1).to(w.dtype))
            cens = batch.censored[idx]
            # rows without a safe draw keep R̂ = 1 (log P_new = log P_old)
            log_r = torch.where(n_safe > 0, log_r, torch.zeros_like(log_r))
            logp = torch.where(cens, logp - batch.log_p_safe_old[idx] - log_r, logp)
        return logp, log_std

    def update(self, batch: Batch, generator: torch.Generator, logp_mode: str = "gaussian",
               mean_ep_cost: float | None = None) -> UpdateStats:
        cfg = self.cfg
        st = UpdateStats()
        if cfg["lr_decay"]:
            frac = max(0.0, 1.0 - self.epochs_done / max(1, self.total_epochs))
            for g in self.pi_opt.param_groups:
                g["lr"] = cfg["lr"] * frac
        lag = 0.0
        if self.lagrange is not None:
            if mean_ep_cost is not None:
                self.lagrange.update(mean_ep_cost)
            lag = self.lagrange.value
        adv = batch.adv
        if cfg["adv_standardize"]:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        if self.lagrange is not None and batch.adv_c is not None:
            adv_c = batch.adv_c
            if cfg["adv_standardize"]:
                adv_c = adv_c - adv_c.mean()  # OmniSafe centres the cost advantage
            adv = (adv - lag * adv_c) / (1.0 + lag)
        B = batch.obs.shape[0]
        mb = cfg["minibatch"]
        for it in range(cfg["update_iters"]):
            perm = torch.randperm(B, generator=generator)
            for start in range(0, B, mb):
                idx = perm[start:start + mb]
                # critics
                self.v_opt.zero_grad()
                loss_v = ((self.critic(batch.obs[idx]) - batch.ret[idx]) ** 2).mean()
                for p in self.critic.parameters():
                    loss_v = loss_v + cfg["critic_norm_coef"] * p.pow(2).sum()
                if self.cost_critic is not None:
                    loss_vc = ((self.cost_critic(batch.obs[idx]) - batch.ret_c[idx]) ** 2).mean()
                    for p in self.cost_critic.parameters():
                        loss_vc = loss_vc + cfg["critic_norm_coef"] * p.pow(2).sum()
                    (loss_v + loss_vc).backward()
                    st.loss_vc = float(loss_vc)
                else:
                    loss_v.backward()
                nn.utils.clip_grad_norm_([p for g in self.v_opt.param_groups for p in g["params"]],
                                         cfg["max_grad_norm"])
                self.v_opt.step()
                # actor
                self.pi_opt.zero_grad()
                logp, log_std = self._logp(batch, idx, logp_mode)
                ratio = torch.exp(logp - batch.logp_old[idx])
                a = adv[idx]
                surr = torch.min(ratio * a, ratio.clamp(1 - cfg["clip"], 1 + cfg["clip"]) * a)
                ent = (log_std + 0.5 * (1.0 + LOG_2PI)).sum(-1).mean()
                loss_pi = -_masked_mean(surr, batch.actor_mask, idx) - cfg["entropy_coef"] * ent
                if not torch.isfinite(loss_pi):
                    # never train on a NaN: it would silently destroy the policy
                    raise FloatingPointError(
                        f"PPO: non-finite policy loss at iteration {it} (log-ratio range "
                        f"[{float((logp - batch.logp_old[idx]).min())}, "
                        f"{float((logp - batch.logp_old[idx]).max())}])")
                loss_pi.backward()
                nn.utils.clip_grad_norm_(self.actor.parameters(), cfg["max_grad_norm"])
                self.pi_opt.step()
                st.loss_pi, st.loss_v, st.entropy = float(loss_pi), float(loss_v), float(ent)
            st.iters = it + 1
            with torch.no_grad():
                logp, _ = self._logp(batch, torch.arange(B), logp_mode)
                log_ratio = logp - batch.logp_old
                # the k3 estimator of KL(old || new), non-negative (Schulman's approximation)
                every = torch.arange(B)
                st.kl = float(_masked_mean(torch.exp(log_ratio) - 1.0 - log_ratio, batch.actor_mask, every))
                st.clip_frac = float(_masked_mean(((torch.exp(log_ratio) - 1.0).abs() > cfg["clip"]).float(),
                                                  batch.actor_mask, every))
            if st.kl > cfg["target_kl"]:
                st.stopped_early = True
                break
        st.lagrange = lag
        self.epochs_done += 1
        return st

    def state_dict(self) -> dict:
        d = {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
             "pi_opt": self.pi_opt.state_dict(), "v_opt": self.v_opt.state_dict(),
             "epochs_done": self.epochs_done}
        if self.cost_critic is not None:
            d["cost_critic"] = self.cost_critic.state_dict()
        if self.lagrange is not None:
            d["lagrange"] = self.lagrange.state_dict()
        return d

    def load_state_dict(self, d: dict) -> None:
        self.actor.load_state_dict(d["actor"])
        self.critic.load_state_dict(d["critic"])
        self.pi_opt.load_state_dict(d["pi_opt"])
        self.v_opt.load_state_dict(d["v_opt"])
        self.epochs_done = int(d["epochs_done"])
        if self.cost_critic is not None:
            self.cost_critic.load_state_dict(d["cost_critic"])
        if self.lagrange is not None:
            self.lagrange.load_state_dict(d["lagrange"])
