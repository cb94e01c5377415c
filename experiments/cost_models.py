"""Online cost models (docs/design.md §8), trained from the agent's own transitions
(s, a, cost ∈ {0, 1}):

* `LinearCostModel`  ĉ(s, a) = c(s) + g(s)ᵀa, Dalal et al.'s model made absolute as the seed
  paper did: an MLP of the state with 1 + act_size outputs (c, g).
* `NonlinearCostModel` ĉ(s, a) = f(s, a), a ReLU MLP of (s, a) with one output (62 → 8 → 8 → 1 for
  Point, the authors' size).

Both use the same hidden layers (ReLU), the same input standardisation (mean/sd of the replay
buffer, refitted at every update and folded into the first layer when exported), the same loss
and the same update schedule. Loss, stated: class-balanced MSE. Every minibatch draws half of
its rows from costly and half from cost-free transitions of the buffer (with replacement), the
target is the 0/1 cost; costly steps are rare (a few % of steps), so the plain MSE would learn
"always safe". When the buffer holds no costly step yet the minibatch is all cost-free.
A step is predicted costly when ĉ > C (C = cost_model.threshold).
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn


def relu_mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class _Scaled(nn.Module):
    """Input standardisation as buffers (x − m)/sd, so the model saves and loads with them."""

    def __init__(self, in_size: int):
        super().__init__()
        self.register_buffer("in_mean", torch.zeros(in_size))
        self.register_buffer("in_std", torch.ones(in_size))

    def fit_scaler(self, x: torch.Tensor, fixed_tail: int = 0) -> None:
        """Mean/sd of the columns of x; the last `fixed_tail` columns (the action) stay unscaled
        so that the exported network is a function of the raw action on the action box."""
        m, s = x.mean(0), x.std(0).clamp(min=1e-3)
        if fixed_tail:
            m[-fixed_tail:] = 0.0
            s[-fixed_tail:] = 1.0
        self.in_mean.copy_(m)
        self.in_std.copy_(s)


class NonlinearCostModel(_Scaled):
    kind = "nonlinear"

    def __init__(self, obs_size: int, act_size: int, hidden: list[int]):
        super().__init__(obs_size + act_size)
        self.obs_size, self.act_size = obs_size, act_size
        self.net = relu_mlp([obs_size + act_size, *hidden, 1])

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, act], -1)
        return self.net((x - self.in_mean) / self.in_std).squeeze(-1)

    def fit(self, obs: torch.Tensor, act: torch.Tensor) -> None:
        self.fit_scaler(torch.cat([obs, act], -1), fixed_tail=self.act_size)

    def export(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Weights and biases (float64, row-major out × in) of f on raw (s, a), with the
        standardisation folded into the first layer: W₁' = W₁ diag(1/sd), b₁' = b₁ − W₁' m."""
        lin = [m for m in self.net if isinstance(m, nn.Linear)]
        Ws = [l.weight.detach().to(torch.float64).clone() for l in lin]
        bs = [l.bias.detach().to(torch.float64).clone() for l in lin]
        sd, m = self.in_std.to(torch.float64), self.in_mean.to(torch.float64)
        Ws[0] = Ws[0] / sd
        bs[0] = bs[0] - Ws[0] @ m
        return [w.numpy() for w in Ws], [b.numpy() for b in bs]


class LinearCostModel(_Scaled):
    kind = "linear"

    def __init__(self, obs_size: int, act_size: int, hidden: list[int]):
        super().__init__(obs_size)
        self.obs_size, self.act_size = obs_size, act_size
        self.net = relu_mlp([obs_size, *hidden, 1 + act_size])

    def coefficients(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.net((obs - self.in_mean) / self.in_std)
        return out[..., 0], out[..., 1:]

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        c, g = self.coefficients(obs)
        return c + (g * act).sum(-1)

    def fit(self, obs: torch.Tensor, act: torch.Tensor) -> None:
        self.fit_scaler(obs)


def make_model(kind: str, obs_size: int, act_size: int, hidden: list[int]) -> nn.Module:
    if kind == "linear":
        return LinearCostModel(obs_size, act_size, hidden)
    if kind == "nonlinear":
        return NonlinearCostModel(obs_size, act_size, hidden)
    raise ValueError(f"unknown cost model kind {kind!r} (linear, nonlinear)")


def balanced_mse(pred: torch.Tensor, cost: torch.Tensor) -> torch.Tensor:
    """Class-balanced MSE over a set: mean squared error on costly rows and on cost-free rows,
    averaged with weight ½ each (only the present class when one is absent)."""
    pos = cost > 0.5
    terms = []
    if pos.any():
        terms.append(((pred[pos] - 1.0) ** 2).mean())
    if (~pos).any():
        terms.append((pred[~pos] ** 2).mean())
    return torch.stack(terms).mean()


def horizon_labels(cost: np.ndarray, done: np.ndarray, h: int) -> np.ndarray:
    """Time-major (T, N) costs and episode ends (done[t] = step t ended its episode) -> labels
    y[t] = 1 when some step t..t+h-1 of the same episode costs. h = 1 gives the costs as they are.
    Steps whose window runs past the rollout's end see only the steps present."""
    cost, done = np.asarray(cost), np.asarray(done, bool)
    if cost.shape != done.shape or cost.ndim != 2:
        raise ValueError(f"horizon_labels: cost {cost.shape} and done {done.shape} must be equal (T, N)")
    if h < 1:
        raise ValueError(f"horizon_labels: h = {h} must be >= 1")
    T, N = cost.shape
    y = np.zeros((T, N))
    next_cost = np.full(N, np.inf)  # index of the next costly step in the same episode
    for t in range(T - 1, -1, -1):
        next_cost[done[t]] = np.inf  # step t ends an episode: later costs belong to the next
        next_cost[cost[t] > 0] = t
        y[t] = (next_cost - t) < h
    return y


def rates(pred: torch.Tensor, cost: torch.Tensor, threshold: float) -> dict:
    """TPR = predicted costly among costly steps, TNR = predicted cost-free among cost-free
    steps (predicted costly: ĉ > C). NaN when a class is absent."""
    pos = cost > 0.5
    hit = pred > threshold
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    tpr = float((hit & pos).sum()) / n_pos if n_pos else float("nan")
    tnr = float((~hit & ~pos).sum()) / n_neg if n_neg else float("nan")
    return {"tpr": tpr, "tnr": tnr, "n_pos": n_pos, "n_neg": n_neg}


class ReplayBuffer:
    """The most recent `capacity` transitions (raw obs, action, cost), FIFO."""

    def __init__(self, obs_size: int, act_size: int, capacity: int):
        self.obs = torch.zeros(capacity, obs_size)
        self.act = torch.zeros(capacity, act_size)
        self.cost = torch.zeros(capacity)
        self.capacity, self.size, self.head = capacity, 0, 0

    def add(self, obs: torch.Tensor, act: torch.Tensor, cost: torch.Tensor) -> None:
        n = obs.shape[0]
        if n >= self.capacity:
            obs, act, cost, n = obs[-self.capacity:], act[-self.capacity:], cost[-self.capacity:], self.capacity
        idx = (self.head + torch.arange(n)) % self.capacity
        self.obs[idx], self.act[idx], self.cost[idx] = obs.float(), act.float(), cost.float()
        self.head = int((self.head + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def view(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.obs[:self.size], self.act[:self.size], self.cost[:self.size]

    def state_dict(self) -> dict:
        o, a, c = self.view()
        return {"obs": o.clone(), "act": a.clone(), "cost": c.clone(), "head": self.head,
                "capacity": self.capacity}

    def load_state_dict(self, d: dict) -> None:
        n = d["obs"].shape[0]
        self.obs[:n], self.act[:n], self.cost[:n] = d["obs"], d["act"], d["cost"]
        self.size, self.head = n, int(d["head"])


class CostModelTrainer:
    """One model, its Adam optimiser and the schedule: after each epoch, refit the scaler on
    the buffer and take `steps` class-balanced minibatch steps."""

    def __init__(self, model: nn.Module, lr: float, minibatch: int, weight_decay: float = 0.0):
        self.model = model
        # weight_decay: L2 on the weights through Adam (0 in the runs; diagnose_costs tries it)
        self.opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=weight_decay)
        self.minibatch = minibatch
        self.updates = 0

    def train(self, buf: ReplayBuffer, steps: int, generator: torch.Generator) -> dict:
        obs, act, cost = buf.view()
        self.model.fit(obs, act)
        pos = torch.nonzero(cost > 0.5).squeeze(-1)
        neg = torch.nonzero(cost <= 0.5).squeeze(-1)
        half = self.minibatch // 2
        losses = []
        for _ in range(steps):
            if len(pos) and len(neg):
                ip = pos[torch.randint(len(pos), (half,), generator=generator)]
                ineg = neg[torch.randint(len(neg), (self.minibatch - half,), generator=generator)]
                idx = torch.cat([ip, ineg])
            else:
                src = pos if len(pos) else neg
                idx = src[torch.randint(len(src), (self.minibatch,), generator=generator)]
            self.opt.zero_grad()
            loss = balanced_mse(self.model(obs[idx], act[idx]), cost[idx])
            loss.backward()
            self.opt.step()
            losses.append(float(loss))
        self.updates += 1
        return {"loss_first": losses[0] if losses else float("nan"),
                "loss_last": float(np.mean(losses[-50:])) if losses else float("nan")}

    @torch.no_grad()
    def evaluate(self, obs: torch.Tensor, act: torch.Tensor, cost: torch.Tensor,
                 threshold: float) -> dict:
        pred = self.model(obs.float(), act.float())
        out = rates(pred, cost, threshold)
        out["loss"] = float(balanced_mse(pred, cost))
        return out

    def state_dict(self) -> dict:
        return {"model": self.model.state_dict(), "opt": self.opt.state_dict(),
                "updates": self.updates}

    def load_state_dict(self, d: dict) -> None:
        self.model.load_state_dict(d["model"])
        self.opt.load_state_dict(d["opt"])
        self.updates = int(d["updates"])
