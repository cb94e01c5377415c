"""Safety layers over a batch of environments (docs/design.md §3.4, §8), all through the
`constellation` module:

* `NoLayer`: the policy's draw a ~ N(μ, σ²) is executed (the environment clips it to the box).
* `LinearLayer`: Dalal's projection of the policy's draw onto {x : c(s) + g(s)ᵀx ≤ C} with
  (c, g) from the online `LinearCostModel` (computed in PyTorch), via `constellation.linear_layer`.
  PPO's log-probability of the executed (projected) action is the untruncated Gaussian density
  of that action.
* `NonlinearLayer`: the policy's Gaussian censored to {a ∈ box : f(s, a) ≤ C} by
  `constellation.censor` with the online `NonlinearCostModel` exported as a `constellation.Network`
  (NumPy arrays, no files) after every cost-model update. Fallbacks: the time-limit fallback
  (least-unsafe cached draw, the paper's Monte Carlo variant) is counted and executed; when the
  root is proven dead (no safe action) the policy's own draw is executed and counted
  (`no_safe="policy"`, the authors' unconstrained replacement), or, with `no_safe="least_cost"`,
  the candidate of least predicted cost among the draw, 63 more policy draws and 64 uniform points
  of the box (smallest predicted violation; counted the same way; PPO's actor skips these rows,
  `Selection.actor_mask`, since no law of the policy drew them).

Every layer returns a `Selection`: the executed actions, the PPO log-probability under the
chosen `logprob` option, and the per-action diagnostics (source, microseconds, safe mass,
distance moved from the policy's draw)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from .ppo import gaussian_logp

# Diagnostics source codes (ours, stable in the JSON outputs).
SRC_POLICY, SRC_PROJECTED, SRC_CENSORED, SRC_TIME_FALLBACK, SRC_NO_SAFE = 0, 1, 2, 3, 4
SOURCE_NAMES = {SRC_POLICY: "policy", SRC_PROJECTED: "projected", SRC_CENSORED: "censored",
                SRC_TIME_FALLBACK: "time-limit-fallback", SRC_NO_SAFE: "no-safe-action"}


@dataclass
class Selection:
    action: np.ndarray                # N × act, float64, what the environment receives
    logp: torch.Tensor                # N, PPO's log π_old of `action`
    source: np.ndarray                # N int8, SRC_*
    microseconds: np.ndarray | None = None   # N, layer time per action
    log_p_safe: np.ndarray | None = None     # N, log P(safe | s) used (censored rows)
    safe_mass_lo: np.ndarray | None = None
    safe_mass_hi: np.ndarray | None = None
    moved: np.ndarray | None = None          # N, ‖action − policy draw‖
    violations: int = 0               # non-fallback actions with model cost > C (must be 0)
    model_cost: np.ndarray | None = None     # N, the censoring/projection model's cost of `action`
    censored: torch.Tensor | None = None     # N bool, logp is a censored density
    actor_mask: np.ndarray | None = None     # N bool, False: not a policy-law action (PPO's actor skips it)
    is_draws: torch.Tensor | None = None
    is_safe: torch.Tensor | None = None
    is_logp_old: torch.Tensor | None = None
    extra: dict = field(default_factory=dict)


class NoLayer:
    name = "none"

    def select(self, obs, mu, log_std, draw, *, seed, active=True) -> Selection:
        n = draw.shape[0]
        return Selection(action=draw.double().numpy(), logp=gaussian_logp(draw, mu, log_std),
                         source=np.full(n, SRC_POLICY, np.int8))


class LinearLayer:
    """Dalal's projection of the policy's draw. The projected action a* is then clipped to the
    action box, which the environment would do anyway: with a small ‖g‖ the closed form moves
    the draw by (c − C)/‖g‖, arbitrarily far (measured: PPO's ratio overflowed to NaN on the
    unclipped a*), so PPO stores and scores the executed action clip(a*). `violations` counts
    projections that miss the model's constraint (must be 0); `clip_broke` counts executed
    actions whose clipping put them back above C."""
    name = "linear"

    def __init__(self, module, model, threshold: float, low=None, high=None):
        self.cx, self.model, self.C = module, model, float(threshold)
        self.low = None if low is None else np.asarray(low, np.float64)
        self.high = None if high is None else np.asarray(high, np.float64)

    def select(self, obs, mu, log_std, draw, *, seed, active=True) -> Selection:
        if not active:
            return NoLayer().select(obs, mu, log_std, draw, seed=seed)
        with torch.no_grad():
            c, g = self.model.coefficients(obs.float())
        c64, g64 = c.double().numpy(), g.double().numpy()
        d64 = draw.double().numpy()
        res = self.cx.linear_layer(c64, g64, d64, self.C)
        proj = np.asarray(res["actions"], dtype=np.float64)
        projected = np.asarray(res["projected"], dtype=bool)
        # unprojected draws are executed as drawn (the environment clips them, as with `none`)
        act = proj if self.low is None else np.where(projected[:, None],
                                                     np.clip(proj, self.low, self.high), proj)
        pred_proj = c64 + (g64 * proj).sum(-1)
        model_cost = c64 + (g64 * act).sum(-1)
        at = torch.from_numpy(act).float()
        return Selection(
            action=act, logp=gaussian_logp(at, mu, log_std),
            source=np.where(projected, SRC_PROJECTED, SRC_POLICY).astype(np.int8),
            moved=np.linalg.norm(act - d64, axis=-1), model_cost=model_cost,
            violations=int((pred_proj > self.C + 1e-9 * (1 + np.abs(c64))).sum()),
            extra={"clip_broke": int((projected & (model_cost > self.C + 1e-9)).sum()),
                   "moved_unclipped_max": float(np.linalg.norm(proj - d64, axis=-1).max())})


def _field(res, name):
    if isinstance(res, dict):
        return res.get(name)
    return getattr(res, name, None)


class NonlinearLayer:
    name = "nonlinear"

    def __init__(self, module, model, threshold: float, low, high, *, logprob: str, mode: str,
                 time_limit_ms: float, is_samples: int, threads: int = 1, no_safe: str = "policy"):
        if no_safe not in ("policy", "least_cost"):
            raise ValueError(f"no_safe must be 'policy' or 'least_cost', got {no_safe!r}")
        self.cx, self.model, self.C = module, model, float(threshold)
        self.no_safe = no_safe
        self.low = np.asarray(low, np.float64)
        self.high = np.asarray(high, np.float64)
        self.logprob, self.mode = logprob, mode
        self.time_limit_ms, self.K, self.threads = time_limit_ms, is_samples, threads
        self.network = None
        self.refresh()

    def refresh(self) -> None:
        """Weights from PyTorch into the engine (after every cost-model update), no files."""
        W, b = self.model.export()
        self.network = self.cx.Network(W, b)

    def select(self, obs, mu, log_std, draw, *, seed, active=True) -> Selection:
        if not active:
            return NoLayer().select(obs, mu, log_std, draw, seed=seed)
        n, d = draw.shape
        std = torch.exp(log_std).double().numpy()
        states = np.ascontiguousarray(obs.double().numpy())
        means = np.ascontiguousarray(mu.double().numpy())
        res = self.cx.censor(self.network, states, means, np.ascontiguousarray(std), self.C,
                             lower=self.low, upper=self.high, mode=self.mode, seed=int(seed),
                             time_limit_ms=float(self.time_limit_ms), threads=self.threads)
        names = list(res["source_names"])
        act = np.array(res["actions"], dtype=np.float64).reshape(n, d)
        no_safe = np.asarray(res["no_safe_action"], dtype=bool).reshape(n)
        src_engine = np.asarray(res["source"]).reshape(n)
        fallback = src_engine == names.index("fallback")
        lo = np.asarray(res["safe_mass_lower"], np.float64).reshape(n)
        hi = np.asarray(res["safe_mass_upper"], np.float64).reshape(n)
        us = np.asarray(res["microseconds"], np.float64).reshape(n)
        d64 = draw.double().numpy()
        # no safe action (or no action at all): the policy's own draw is executed, counted
        no_action = no_safe | ~np.all(np.isfinite(act), axis=1)
        act = np.where(no_action[:, None], d64, act)
        if self.no_safe == "least_cost" and no_action.any():
            rows = torch.from_numpy(no_action)
            std_rows = torch.exp(log_std).double().expand(mu.shape)[rows]
            act[no_action] = self._least_cost(states[no_action], mu[rows], std_rows, d64[no_action], seed)
            actor_mask = ~no_action
        else:
            actor_mask = None
        source = np.full(n, SRC_CENSORED, np.int8)
        source[fallback] = SRC_TIME_FALLBACK
        source[no_action] = SRC_NO_SAFE
        at = torch.from_numpy(act).float()
        # independent check on the engine's float64 copy of the exported model
        f_engine = np.asarray(self.network.evaluate(np.concatenate([states, act], 1)))[:, 0]
        ok = source == SRC_CENSORED
        violations = int((f_engine[ok] > self.C).sum())
        logp = gaussian_logp(at, mu, log_std)
        sel = Selection(action=act, logp=logp, source=source, microseconds=us,
                        safe_mass_lo=lo, safe_mass_hi=hi,
                        moved=np.linalg.norm(act - d64, axis=-1), model_cost=f_engine,
                        violations=violations, actor_mask=actor_mask,
                        extra={"engine_log_density": np.asarray(res["log_density"]).reshape(n),
                               "engine_source": src_engine, "source_names": names})
        # log N(I ∩ S) = log N(I) + log P(safe | I), P(safe | I) the midpoint of the
        # constellation's certified interval (log space)
        mid = np.sqrt(np.maximum(lo, 1e-300) * np.maximum(hi, 1e-300))
        log_box = box_log_mass(means, std, self.low, self.high)
        sel.log_p_safe = np.where(ok, log_box + np.log(np.maximum(mid, 1e-300)), 0.0)
        if self.logprob == "censored":
            cens = torch.from_numpy(ok)
            sel.censored = cens
            sel.logp = torch.where(cens, logp - torch.from_numpy(sel.log_p_safe).float(), logp)
            g = torch.Generator().manual_seed(int(seed) ^ 0x5EED)
            eps = torch.randn(n, self.K, d, generator=g)
            draws = mu.unsqueeze(1) + torch.exp(log_std).unsqueeze(1) * eps
            lp = gaussian_logp(draws, mu.unsqueeze(1), log_std.unsqueeze(1))
            flat = draws.reshape(-1, d).double().numpy()
            srep = np.repeat(states, self.K, axis=0)
            fv = np.asarray(self.network.evaluate(np.concatenate([srep, flat], 1)))[:, 0]
            inbox = np.all((flat >= self.low) & (flat <= self.high), axis=1)
            safe = torch.from_numpy((fv <= self.C) & inbox).reshape(n, self.K)
            sel.is_draws, sel.is_safe, sel.is_logp_old = draws, safe, lp
        return sel


    LEAST_COST_DRAWS = 64     # policy draws (the executed draw first) and as many box points

    def _least_cost(self, states, mu, std, draw, seed) -> np.ndarray:
        """Per row, the candidate of least model cost: the policy's draw clipped to the box, 63
        more policy draws clipped, 64 uniform points of the box (seeded from the step's seed)."""
        n, d, k = draw.shape[0], draw.shape[1], self.LEAST_COST_DRAWS
        g = torch.Generator().manual_seed(int(seed) ^ 0x1EA57)
        eps = torch.randn(n, k - 1, d, generator=g, dtype=torch.float64)
        gauss = mu.double().unsqueeze(1) + std.unsqueeze(1) * eps
        box = torch.rand(n, k, d, generator=g, dtype=torch.float64)
        low, high = torch.from_numpy(self.low), torch.from_numpy(self.high)
        cand = torch.cat([torch.from_numpy(draw).unsqueeze(1), gauss, low + (high - low) * box], 1)
        cand = torch.maximum(torch.minimum(cand, high), low).numpy()          # n × 2k × d
        flat = cand.reshape(-1, d)
        srep = np.repeat(states, 2 * k, axis=0)
        f = np.asarray(self.network.evaluate(np.concatenate([srep, flat], 1)))[:, 0].reshape(n, 2 * k)
        return cand[np.arange(n), np.argmin(f, axis=1)]


def box_log_mass(mu: np.ndarray, std: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """log N(I) per row for a diagonal Gaussian on the box [low, high] (float64)."""
    m, s = torch.from_numpy(mu), torch.from_numpy(np.broadcast_to(std, mu.shape).copy())
    a = (torch.from_numpy(low) - m) / s
    b = (torch.from_numpy(high) - m) / s
    # P(a < Z < b) = Φ(b) − Φ(a), computed on the side with the smaller tail for accuracy
    flip = a > 0
    a2, b2 = torch.where(flip, -b, a), torch.where(flip, -a, b)
    p = (torch.special.ndtr(b2) - torch.special.ndtr(a2)).clamp(min=1e-300)
    return torch.log(p).sum(-1).numpy()
