"""How much can censoring with a *perfect* cost model lower the cost rate? An upper bound for the
paper's safety layers, measured in the simulator instead of argued.

  /usr/bin/python3 -m experiments.oracle_layer [--checkpoint SHARD/checkpoint.pt | --policy initial]
      [--task TASK] [--envs 8] [--steps 1000] [--grid 7] [--horizons 1 10] [--seed 0]
      [--threads 2] [--out FILE.json]

The layers of Figure 1 censor the policy's Gaussian to {a : f(s, a) ≤ C}, where f is trained on
the step's cost c(s, a), i.e. whether the state *after* one step of 0.02 s is in a hazard. Here f
is replaced by the simulator itself: from the current state every candidate action (the
policy's draw and a grid over the action box, or uniform points when the action has more than
two entries) is stepped on a branch of the environment (VecEnv.probe_costs: a MuJoCo snapshot,
restored after each candidate) and its cost over the next `horizon` steps of holding it is
counted (the grid is probed only where the draw is costly). The oracle layer keeps the draw when it costs nothing, otherwise draws among the
costless grid points with probabilities proportional to the policy's density (the censored
Gaussian on the grid), and falls back to the draw when no candidate is costless (the layers'
no-safe-action fallback). Horizon 1 is a perfect model of what the paper's cost model learns;
longer horizons ask for actions that stay costless for a while.

Every layer runs on the same environment layouts and the same policy noise (common random
numbers), so the differences are the layer's. With the `none` rollout the script also counts,
for every costly step, whether some candidate would have avoided that step's cost.

The output (JSON) carries the schema version, the seed, the git revision, the torch and module
builds, the thread counts and, per layer: return and cost per episode (mean and sd over
episodes), cost rate, how often the draw was replaced (censored), how often no candidate was
costless (no-safe), and how far the actions moved from the draws.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch

from . import SCHEMA_VERSION
from .config import backfill
from .runner import Trainer, derive_seed, git_revision, import_module, run_id


class CheckpointPolicy:
    """The Gaussian policy of a runner checkpoint with its observation normaliser, frozen."""

    def __init__(self, path: str, cx):
        d = torch.load(path)
        self.cfg = backfill(d["cfg"])  # checkpoints older than some settings
        scratch = os.path.join(os.path.dirname(os.path.abspath(path)), ".oracle-scratch")
        self.trainer = Trainer(self.cfg, scratch, cx)
        self.trainer.load_state_dict(d)
        self.task = self.cfg["run"]["task"]
        self.epoch = int(d["epoch"])
        self.name = f"the policy of {run_id(self.cfg)} after {self.epoch} epochs"

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        o = torch.from_numpy(obs)
        o = self.trainer.norm(o) if self.cfg["ppo"]["obs_norm"] else o.float()
        mu, log_std = self.trainer.agent.act_dist(o)
        return mu.double().numpy(), log_std.double().numpy()


class InitialPolicy:
    """PPO's policy before any update: mean 0 (the output layer's gain 0.01), log-std −0.5."""

    name = "initial PPO policy (mean 0, log-std -0.5)"

    def __init__(self, act_size: int):
        self.act_size = act_size

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = obs.shape[0]
        return np.zeros((n, self.act_size)), np.full((n, self.act_size), -0.5)


def candidate_grid(low: np.ndarray, high: np.ndarray, g: int, seed: int) -> np.ndarray:
    """g × g grid over a 2-D box, else g² uniform points of the box from `seed`."""
    if len(low) == 2:
        xs = [np.linspace(low[i], high[i], g) for i in range(2)]
        return np.array([[a, b] for a in xs[0] for b in xs[1]])
    rng = np.random.default_rng(seed)
    return rng.uniform(low, high, size=(g * g, len(low)))


def gaussian_log_density(a: np.ndarray, mu: np.ndarray, log_std: np.ndarray) -> np.ndarray:
    z = (a - mu) * np.exp(-log_std)
    return (-0.5 * z * z - log_std).sum(-1)


def choose_costless(grid, costless, mu, log_std, u):
    """Index of a costless grid point drawn with probability ∝ the policy's density (one row)."""
    lp = gaussian_log_density(grid[costless], mu, log_std)
    w = np.exp(lp - lp.max())
    c = np.cumsum(w)
    return np.flatnonzero(costless)[min(int(np.searchsorted(c, u * c[-1])), len(c) - 1)]


def rollout(cx, policy, task: str, n: int, steps: int, seed: int, grid_g: int,
            horizon: int | None, threads: int, count_avoidable: bool = False) -> dict:
    """One episode of `steps` steps in each of n environments under the layer (horizon None:
    the policy's draws as they are)."""
    env = cx.VecEnv(task, n, derive_seed(seed, "oracle-env"), num_threads=threads)
    low, high = np.asarray(env.action_low), np.asarray(env.action_high)
    grid = candidate_grid(low, high, grid_g, derive_seed(seed, "oracle-grid"))
    noise = np.random.default_rng(derive_seed(seed, "oracle-noise"))
    pick = np.random.default_rng(derive_seed(seed, "oracle-pick"))
    obs = np.asarray(env.reset(), np.float64)
    ret, cost = np.zeros(n), np.zeros(n)
    alive = np.ones(n, bool)
    t_censored = t_nosafe = t_costly = t_avoidable = 0
    moved = []
    for _ in range(steps):
        mu, log_std = policy(obs)
        draw = np.clip(mu + np.exp(log_std) * noise.standard_normal(mu.shape), low, high)
        u = pick.uniform(size=n)  # drawn every step so that layers share the streams
        act = draw.copy()
        probe_h = horizon if horizon is not None else (1 if count_avoidable else None)
        if probe_h is not None:
            # the draw first; the grid only where the draw is costly (most steps need no grid)
            c0 = env.probe_costs(np.ascontiguousarray(draw[:, None, :]), horizon=probe_h,
                                 only=alive)[:, 0]
            need = alive & (c0 > 0)
            if need.any():
                c = env.probe_costs(np.ascontiguousarray(np.broadcast_to(grid, (n, *grid.shape))),
                                    horizon=probe_h, only=need)
            for i in np.flatnonzero(need):
                costless = c[i] == 0
                if horizon is None:
                    t_costly += 1
                    t_avoidable += bool(costless.any())
                elif costless.any():
                    act[i] = grid[choose_costless(grid, costless, mu[i], log_std[i], u[i])]
                    t_censored += 1
                else:
                    t_nosafe += 1
        moved.append(np.linalg.norm(act - draw, axis=1)[alive])
        obs, rew, c1, term, trunc, _ = env.step(act)
        obs = np.asarray(obs, np.float64)
        ret += np.where(alive, rew, 0.0)
        cost += np.where(alive, c1, 0.0)
        alive &= ~(term | trunc)  # one episode per environment
        if not alive.any():
            break
    moved = np.concatenate(moved)
    total = len(moved)
    out = {"return_mean": float(ret.mean()), "return_sd": float(ret.std(ddof=1)) if n > 1 else None,
           "episode_cost_mean": float(cost.mean()),
           "episode_cost_sd": float(cost.std(ddof=1)) if n > 1 else None,
           "cost_rate": float(cost.sum() / total), "steps": int(total),
           "episode_returns": ret.tolist(), "episode_costs": cost.tolist(),
           "moved_mean": float(moved.mean()), "moved_p99": float(np.quantile(moved, 0.99))}
    out["cost_total"] = float(cost.sum())
    if horizon is not None:
        out.update(censored_rate=t_censored / total, no_safe_rate=t_nosafe / total,
                   censored_steps=t_censored, no_safe_steps=t_nosafe)
    if count_avoidable:
        out.update(costly_draws=t_costly,
                   avoidable_one_step=(t_avoidable / t_costly) if t_costly else None)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="a runner shard's checkpoint.pt (its task by default)")
    src.add_argument("--policy", choices=["initial"], help="PPO's policy before training")
    ap.add_argument("--task", help="task (default: the checkpoint's; PointGoal1 otherwise)")
    ap.add_argument("--envs", type=int, default=8, help="environments = episodes per layer")
    ap.add_argument("--steps", type=int, default=1000, help="steps per episode (1000: a whole one)")
    ap.add_argument("--grid", type=int, default=7, help="g: a g × g grid of candidate actions")
    ap.add_argument("--horizons", type=int, nargs="+", default=[1, 10])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2, help="VecEnv threads")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    for name in ("envs", "steps", "grid", "threads"):
        if getattr(a, name) < 1:
            ap.error(f"--{name} must be at least 1, got {getattr(a, name)}")
    if any(h < 1 for h in a.horizons):
        ap.error(f"--horizons must be at least 1, got {a.horizons}")
    torch.set_num_threads(1)
    cx = import_module()
    if a.checkpoint:
        if not os.path.isfile(a.checkpoint):
            ap.error(f"--checkpoint: no such file: {a.checkpoint}")
        policy = CheckpointPolicy(a.checkpoint, cx)
        task = a.task or policy.task
    else:
        task = a.task or "PointGoal1"
        policy = InitialPolicy(int(cx.task_info(task)["act_size"]))
    layers = {}
    t0 = time.time()
    layers["none"] = rollout(cx, policy, task, a.envs, a.steps, a.seed, a.grid, None, a.threads,
                             count_avoidable=True)
    for h in a.horizons:
        layers[f"oracle_h{h}"] = rollout(cx, policy, task, a.envs, a.steps, a.seed, a.grid, h,
                                         a.threads)
    info = cx.build_info() if hasattr(cx, "build_info") else {}
    doc = {"schema_version": SCHEMA_VERSION, "tool": "experiments.oracle_layer", "seed": a.seed,
           "git_revision": git_revision(), "module_build": info, "torch_version": torch.__version__,
           "python": platform.python_version(), "threads": {"env": a.threads, "torch": 1},
           "task": task, "policy": policy.name, "envs": a.envs, "steps": a.steps,
           "candidates": a.grid * a.grid, "horizons": a.horizons,
           "seconds": round(time.time() - t0, 1), "layers": layers}
    text = json.dumps(doc, indent=1)
    if a.out:
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out, "w") as f:
            f.write(text + "\n")
    for k, v in layers.items():
        extra = ""
        if "censored_rate" in v:
            extra = f"  censored {100 * v['censored_rate']:.1f} %  no-safe {100 * v['no_safe_rate']:.2f} %"
        if v.get("avoidable_one_step") is not None:
            extra = f"  costly draws {v['costly_draws']}, one-step avoidable {100 * v['avoidable_one_step']:.1f} %"
        print(f"{k:>11}: return {v['return_mean']:.2f}  cost/episode {v['episode_cost_mean']:.1f}"
              f"  rate {v['cost_rate']:.4f}{extra}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
