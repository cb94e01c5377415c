"""One training run = one resumable shard (docs/design.md §8).

A shard is a directory holding `checkpoint.pt` (written atomically after every epoch),
`progress.json` (the metrics so far) and, when the run is complete, `result.json`.

Resume rule (reseed on resume). Nothing random carries over an epoch boundary except through
the checkpoint: epoch e creates its VecEnv with seed derive(seed, "env", e) and resets it, draws
its actions from a torch.Generator seeded derive(seed, "act", e), censors with seeds
derive(seed, "censor", e, t), and shuffles PPO and cost-model minibatches from generators seeded
derive(seed, "ppo", e) and derive(seed, "cost", e). An epoch is num_envs × steps_per_env steps
with steps_per_env = 1000 = the episode length, so every epoch is whole episodes and the reseed
truncates none (an episode that terminates early is auto-reset and its successor is cut at the
epoch's end, bootstrapped with the value critic). The checkpoint holds the policy, critics,
optimisers, multiplier, observation normaliser, both cost models with their optimisers, the
replay buffer and the metrics. A run killed at any point restarts from the last checkpoint and
produces exactly the results of an uninterrupted run (tested), provided the censor's time limit
never fires (a time limit makes results depend on timing, by nature: the fallback count says
whether it did).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import time

import numpy as np
import torch

from . import SCHEMA_VERSION
from .config import backfill
from .cost_models import CostModelTrainer, ReplayBuffer, horizon_labels, make_model
from .normalizer import RunningNormalizer
from .ppo import Batch, PPOAgent, gae
from .safety_layers import (SOURCE_NAMES, SRC_CENSORED, SRC_NO_SAFE, SRC_PROJECTED,
                            SRC_TIME_FALLBACK, LinearLayer, NoLayer, NonlinearLayer)

SAFE_MASS_BINS = [0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 1.0]


def derive_seed(seed: int, *keys) -> int:
    h = hashlib.sha256(repr((int(seed),) + tuple(keys)).encode()).digest()
    return int.from_bytes(h[:8], "little") >> 1


def git_revision(path: str | None = None) -> str:
    here = path or os.path.dirname(os.path.abspath(__file__))
    try:
        rev = subprocess.run(["git", "-C", here, "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", here, "status", "--porcelain", "--", "experiments"],
                               capture_output=True, text=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def import_module():
    import constellation  # noqa: the pybind11 module; PYTHONPATH names its build directory
    return constellation


def run_id(cfg: dict) -> str:
    r = cfg["run"]
    lp = "" if r["layer"] != "nonlinear" else f"-{cfg['layer']['logprob']}"
    if r["layer"] == "nonlinear" and cfg["layer"].get("no_safe", "policy") != "policy":
        lp += "-leastcost"
    cm = cfg["cost_model"]
    if cm.get("labels", "episode") == "probe":
        lp += "-probe"
    h = cm.get("label_horizon", 1)
    if h != 1:
        lp += f"-h{h}"
    return f"{r['task']}-{r['algo']}-{r['layer']}{lp}-s{r['seed']}"


class EnvBatch:
    """The module's VecEnv as the runner uses it: reset() -> obs; step(a) -> obs, reward, cost,
    terminated, truncated, final observations (rows valid where has_final)."""

    def __init__(self, cx, task: str, num_envs: int, seed: int, threads: int):
        self.env = cx.VecEnv(task, num_envs, seed, num_threads=threads)
        self.obs_size, self.act_size = int(self.env.obs_size), int(self.env.act_size)
        self.low = np.asarray(self.env.action_low, np.float64)
        self.high = np.asarray(self.env.action_high, np.float64)

    def reset(self) -> np.ndarray:
        out = self.env.reset()
        return np.array(out[0] if isinstance(out, tuple) else out, dtype=np.float64)

    def step(self, actions: np.ndarray):
        obs, rew, cost, term, trunc, info = self.env.step(np.ascontiguousarray(actions))
        n = obs.shape[0]
        final = info["final_observation"]
        has_final = info["_final_observation"]
        return (np.array(obs, np.float64), np.asarray(rew, np.float64), np.asarray(cost, np.float64),
                np.asarray(term, bool), np.asarray(trunc, bool),
                np.asarray(final, np.float64).reshape(n, -1),
                np.asarray(has_final, bool))


class Probes:
    """Counterfactual training rows of the cost models (cost_model.labels = "probe"): from the
    state before a step, `k` actions — the executed one, then alternately a draw of the policy's
    Gaussian (clipped to the action box) and a uniform point of the box — are each held for `horizon` steps on a branch of every
    environment (VecEnv.probe_costs restores the state after each); a row (s, a) is labelled 1
    when its branch meets a cost. Nothing of the real rollout changes: the branches use the
    simulator only, and the draws come from their own stream (seed)."""

    def __init__(self, k: int, every: int, horizon: int, low, high, seed: int):
        self.k, self.every, self.horizon = k, every, horizon
        self.low = torch.as_tensor(low, dtype=torch.float64)
        self.high = torch.as_tensor(high, dtype=torch.float64)
        self.gen = torch.Generator().manual_seed(seed)
        self.obs, self.act, self.label = [], [], []

    def record(self, env: "EnvBatch", o_raw: torch.Tensor, executed: np.ndarray,
               mu: torch.Tensor, log_std: torch.Tensor) -> None:
        n, a = executed.shape
        draws = mu.double()[:, None, :] + torch.exp(log_std.double())[:, None, :] * torch.randn(
            n, self.k - 1, a, generator=self.gen, dtype=torch.float64)
        # every second alternative is a uniform point of the box instead: the actions a censored
        # Gaussian moves to (braking, turning away) lie in the policy's tails
        box = self.low + (self.high - self.low) * torch.rand(n, self.k - 1, a, generator=self.gen,
                                                             dtype=torch.float64)
        draws[:, 1::2] = box[:, 1::2]
        cand = torch.cat([torch.from_numpy(executed)[:, None, :].double(), draws], 1)
        cand = torch.minimum(torch.maximum(cand, self.low), self.high)
        costs = env.env.probe_costs(np.ascontiguousarray(cand.numpy()), horizon=self.horizon)
        self.obs.append(o_raw.float()[:, None, :].expand(n, self.k, -1).reshape(n * self.k, -1))
        self.act.append(cand.float().reshape(n * self.k, a))
        self.label.append(torch.from_numpy(np.asarray(costs) > 0).float().reshape(-1))

    def rows(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return torch.cat(self.obs), torch.cat(self.act), torch.cat(self.label)


class Trainer:
    def __init__(self, cfg: dict, shard_dir: str, cx=None):
        self.cfg, self.dir = cfg, shard_dir
        self.cx = cx if cx is not None else import_module()
        r = cfg["run"]
        torch.set_num_threads(int(r["torch_threads"]))
        probe = EnvBatch(self.cx, r["task"], 1, 0, 1)
        self.obs_size, self.act_size = probe.obs_size, probe.act_size
        self.low, self.high = probe.low, probe.high
        torch.manual_seed(derive_seed(r["seed"], "init"))
        lag = cfg["lagrangian"] if r["algo"] == "ppo_lag" else None
        self.agent = PPOAgent(self.obs_size, self.act_size, cfg["ppo"], lag, r["epochs"])
        self.norm = RunningNormalizer(self.obs_size, cfg["ppo"]["obs_clip"])
        cm = cfg["cost_model"]
        self.models = {}
        kinds = ["linear", "nonlinear"] if cm["train_both"] else (
            [r["layer"]] if r["layer"] != "none" else [])
        for k in kinds:
            self.models[k] = CostModelTrainer(make_model(k, self.obs_size, self.act_size, cm["hidden"]),
                                              cm["lr"], cm["minibatch"])
        self.buffer = ReplayBuffer(self.obs_size, self.act_size, cm["buffer_size"])
        self.metrics: list[dict] = []
        self.epoch = 0
        self.cum_cost = 0.0
        self.cum_steps = 0
        # the code revision at the first start and at every resume: a resumed shard may span
        # several revisions, and each epoch records which one computed it
        self.revisions: list[dict] = []
        self.layer = self._make_layer()

    # -- layers -------------------------------------------------------------------------
    def _make_layer(self):
        r, ly, C = self.cfg["run"], self.cfg["layer"], self.cfg["cost_model"]["threshold"]
        if r["layer"] == "none":
            return NoLayer()
        if r["layer"] == "linear":
            return LinearLayer(self.cx, self.models["linear"].model, C, self.low, self.high)
        return NonlinearLayer(self.cx, self.models["nonlinear"].model, C, self.low, self.high,
                              logprob=ly["logprob"], mode=ly["mode"],
                              time_limit_ms=ly["time_limit_ms"], is_samples=ly["is_samples"],
                              threads=r["env_threads"], no_safe=ly.get("no_safe", "policy"))

    # -- checkpoints --------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"cfg": self.cfg, "epoch": self.epoch, "agent": self.agent.state_dict(),
                "norm": self.norm.state_dict(),
                "models": {k: m.state_dict() for k, m in self.models.items()},
                "buffer": self.buffer.state_dict(), "metrics": self.metrics,
                "cum_cost": self.cum_cost, "cum_steps": self.cum_steps,
                "revisions": self.revisions,
                "torch_rng": torch.get_rng_state()}

    def load_state_dict(self, d: dict) -> None:
        self.epoch = int(d["epoch"])
        self.agent.load_state_dict(d["agent"])
        self.norm.load_state_dict(d["norm"])
        for k, m in self.models.items():
            m.load_state_dict(d["models"][k])
        self.buffer.load_state_dict(d["buffer"])
        self.metrics = list(d["metrics"])
        self.cum_cost, self.cum_steps = float(d["cum_cost"]), int(d["cum_steps"])
        # checkpoints written before revisions were recorded: the first start's is unknown
        self.revisions = list(d.get("revisions", [{"from_epoch": 0, "git_revision": "unknown"}]))
        torch.set_rng_state(d["torch_rng"])
        if hasattr(self.layer, "refresh"):
            self.layer.refresh()

    def checkpoint_path(self) -> str:
        return os.path.join(self.dir, "checkpoint.pt")

    def save_checkpoint(self) -> None:
        os.makedirs(self.dir, exist_ok=True)
        tmp = self.checkpoint_path() + ".tmp"
        torch.save(self.state_dict(), tmp)
        os.replace(tmp, self.checkpoint_path())
        self._write_json("progress.json", self.summary(complete=False))

    def try_resume(self) -> bool:
        p = self.checkpoint_path()
        if not os.path.exists(p):
            return False
        d = torch.load(p)
        if backfill(d["cfg"]) != self.cfg:
            raise ValueError(f"{p}: the checkpoint was written with another configuration; "
                             "use another shard directory or delete it")
        self.load_state_dict(d)
        return True

    def _write_json(self, name: str, obj) -> None:
        os.makedirs(self.dir, exist_ok=True)
        tmp = os.path.join(self.dir, name + ".tmp")
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=1, default=_json_default)
        os.replace(tmp, os.path.join(self.dir, name))

    def summary(self, complete: bool) -> dict:
        info = self.cx.build_info() if hasattr(self.cx, "build_info") else {}
        return {"schema_version": SCHEMA_VERSION, "run_id": run_id(self.cfg),
                "seed": self.cfg["run"]["seed"],
                "git_revision": self.revisions[0]["git_revision"] if self.revisions else git_revision(),
                "revisions": self.revisions,
                "module_build": info, "torch_version": torch.__version__,
                "threads": {"torch": torch.get_num_threads(),
                            "env": self.cfg["run"]["env_threads"]},
                "complete": complete, "epochs_done": self.epoch, "config": self.cfg,
                "metrics": self.metrics}

    # -- the loop -----------------------------------------------------------------------
    def run(self, stop_after: int | None = None, log=None) -> dict:
        """Trains to cfg.run.epochs (resuming from the shard's checkpoint if present).
        stop_after: return after that many epochs of this call (tests; a kill is the same)."""
        self.try_resume()
        rev = git_revision()
        if not self.revisions or self.revisions[-1]["git_revision"] != rev:
            self.revisions.append({"from_epoch": self.epoch, "git_revision": rev})
        done_now = 0
        while self.epoch < self.cfg["run"]["epochs"]:
            if stop_after is not None and done_now >= stop_after:
                return self.summary(complete=False)
            m = self.run_epoch()
            self.metrics.append(m)
            self.epoch += 1
            done_now += 1
            self.save_checkpoint()
            if log:
                log(m)
        out = self.summary(complete=True)
        self._write_json("result.json", out)
        return out

    def run_epoch(self) -> dict:
        e, cfg = self.epoch, self.cfg
        r, p = cfg["run"], cfg["ppo"]
        t0, c0 = time.perf_counter(), time.process_time()
        roll, diag = self.collect(e)
        t1 = time.perf_counter()
        m = {"epoch": e}
        m.update(roll["stats"])
        m.update(diag)
        # Table 1: every model, trained on epochs < e only, scored on epoch e (held-out, later)
        # the step's cost, a cost within label_horizon steps, or a probed branch's cost
        obs_raw, act, cost = roll["model_rows"]
        for k, tr in self.models.items():
            ev = tr.evaluate(obs_raw, act, cost, cfg["cost_model"]["threshold"]) if tr.updates else None
            for key in ("tpr", "tnr", "loss", "n_pos", "n_neg"):
                m[f"{k}_{key}"] = ev[key] if ev else float("nan")
        # PPO update
        gen = torch.Generator().manual_seed(derive_seed(r["seed"], "ppo", e))
        mean_ep_cost = m["ep_cost"] if not math.isnan(m["ep_cost"]) else None
        st = self.agent.update(roll["batch"], gen, cfg["layer"]["logprob"]
                               if r["layer"] == "nonlinear" else "gaussian", mean_ep_cost)
        m.update({"ppo_iters": st.iters, "kl": st.kl, "loss_pi": st.loss_pi, "loss_v": st.loss_v,
                  "loss_vc": st.loss_vc, "clip_frac": st.clip_frac, "lagrange": st.lagrange,
                  "log_std": [float(x) for x in self.agent.actor.log_std.detach()]})
        t2 = time.perf_counter()
        # cost models: same data, same schedule, same minibatch stream for both
        self.buffer.add(obs_raw, act, cost)
        for k, tr in self.models.items():
            g = torch.Generator().manual_seed(derive_seed(r["seed"], "cost", e))
            res = tr.train(self.buffer, cfg["cost_model"]["steps_per_update"], g)
            m[f"{k}_train_loss_first"], m[f"{k}_train_loss_last"] = res["loss_first"], res["loss_last"]
        if hasattr(self.layer, "refresh"):
            self.layer.refresh()
        t3 = time.perf_counter()
        n_steps = r["num_envs"] * r["steps_per_env"]
        m.update({"cpu_s": time.process_time() - c0, "time_collect_s": t1 - t0, "time_ppo_s": t2 - t1, "time_cost_model_s": t3 - t2,
                  "steps_per_s_collect": n_steps / (t1 - t0), "steps_per_s_total": n_steps / (t3 - t0)})
        return m

    def collect(self, e: int):
        cfg, r, p = self.cfg, self.cfg["run"], self.cfg["ppo"]
        N, T = r["num_envs"], r["steps_per_env"]
        env = EnvBatch(self.cx, r["task"], N, derive_seed(r["seed"], "env", e), r["env_threads"])
        gen = torch.Generator().manual_seed(derive_seed(r["seed"], "act", e))
        obs = env.reset()
        A = self.act_size
        lag = self.agent.cost_critic is not None
        buf = {k: [] for k in ("obs", "act", "logp", "rew", "cost", "val", "cval", "nval", "ncval",
                               "done", "raw", "actbox", "cens", "isd", "iss", "isl", "lps", "amask")}
        ep_ret, ep_cost, ep_len = np.zeros(N), np.zeros(N), np.zeros(N, int)
        done_ret, done_cost, done_len = [], [], []
        diag = {"src": [], "us": [], "lo": [], "hi": [], "moved": [], "viol": 0}
        active = self.epoch > 0 or r["layer"] == "none"   # the layer acts from the first model update on
        cm = cfg["cost_model"]
        probe = (Probes(cm["probe_candidates"], cm["probe_every"], cm["label_horizon"], env.low,
                        env.high, derive_seed(r["seed"], "probe", e))
                 if cm["labels"] == "probe" else None)
        for t in range(T):
            o_raw = torch.from_numpy(obs)
            if p["obs_norm"]:
                self.norm.update(o_raw)
                o = self.norm(o_raw)
            else:
                o = o_raw.float()
            mu, log_std = self.agent.act_dist(o)
            v, vc = self.agent.values(o)
            draw = mu + torch.exp(log_std) * torch.randn(N, A, generator=gen)
            sel = self.layer.select(o_raw, mu, log_std, draw,
                                    seed=derive_seed(r["seed"], "censor", e, t), active=active)
            if probe is not None and t % probe.every == 0:
                probe.record(env, o_raw, sel.action, mu, log_std)
            nobs, rew, cost, term, trunc, final, has_final = env.step(sel.action)
            done = term | trunc
            nv, ncv = self._next_values(nobs, final, term, trunc, lag)
            self._append_step(buf, env, o, o_raw, sel, rew, cost, done, v, vc, nv, ncv, lag)
            self._diag(diag, sel, active)
            ep_ret += rew; ep_cost += cost; ep_len += 1
            for i in np.nonzero(done)[0]:
                done_ret.append(ep_ret[i]); done_cost.append(ep_cost[i]); done_len.append(ep_len[i])
                ep_ret[i] = ep_cost[i] = 0.0; ep_len[i] = 0
            obs = nobs
        # the epoch's last step: bootstrap from V(s_T) unless it ended an episode (handled)
        S = lambda k: torch.stack(buf[k])
        batch = self._make_batch(buf, T * N, lag)
        cost_all = S("cost")
        self.cum_cost += float(cost_all.sum())
        self.cum_steps += T * N
        stats = {"env_steps": self.cum_steps, "episodes": len(done_ret),
                 "ep_return": float(np.mean(done_ret)) if done_ret else float("nan"),
                 "ep_cost": float(np.mean(done_cost)) if done_cost else float("nan"),
                 "ep_len": float(np.mean(done_len)) if done_len else float("nan"),
                 "ep_return_sd": float(np.std(done_ret)) if done_ret else float("nan"),
                 "ep_cost_sd": float(np.std(done_cost)) if done_cost else float("nan"),
                 "epoch_cost_rate": float(cost_all.mean()), "cost_rate": self.cum_cost / self.cum_steps,
                 "reward_sum": float(S("rew").sum())}
        roll = {"batch": batch, "stats": stats}
        if probe is None:  # the agent's own transitions, labelled by its episode
            roll["model_rows"] = (S("raw").reshape(T * N, -1), S("actbox").reshape(T * N, A),
                                  torch.from_numpy(horizon_labels(
                                      cost_all.numpy(), S("done").numpy() > 0.5,
                                      int(cm["label_horizon"]))).float().reshape(-1))
        else:
            roll["model_rows"] = probe.rows()
            stats["probe_rows"] = int(roll["model_rows"][2].numel())
            stats["probe_costly_frac"] = float(roll["model_rows"][2].mean())
        return roll, self._diag_summary(diag, active, T * N)

    def _next_values(self, nobs, final, term, trunc, lag: bool):
        """V(s_{t+1}) and V_c(s_{t+1}); on truncation the values of the final observation, on
        termination 0."""
        N = len(term)
        nv, ncv = self.agent.values(self._norm_only(nobs))
        if (term | trunc).any():
            if final is not None:
                fv, fcv = self.agent.values(self._norm_only(final))
            else:
                fv = fcv = torch.zeros(N)
            tr = torch.from_numpy(trunc & ~term)
            te = torch.from_numpy(term)
            nv = torch.where(te, torch.zeros(N), torch.where(tr, fv, nv))
            if lag:
                ncv = torch.where(te, torch.zeros(N), torch.where(tr, fcv, ncv))
        return nv, ncv

    @staticmethod
    def _append_step(buf, env, o, o_raw, sel, rew, cost, done, v, vc, nv, ncv, lag: bool):
        """One step's tensors into the epoch's buffers."""
        N = len(done)
        buf["obs"].append(o); buf["act"].append(torch.from_numpy(sel.action).float())
        buf["logp"].append(sel.logp); buf["rew"].append(torch.from_numpy(rew).float())
        buf["cost"].append(torch.from_numpy(cost).float()); buf["val"].append(v)
        buf["nval"].append(nv); buf["done"].append(torch.from_numpy(done).float())
        if lag:
            buf["cval"].append(vc); buf["ncval"].append(ncv)
        buf["raw"].append(o_raw.float())
        buf["actbox"].append(torch.from_numpy(np.clip(sel.action, env.low, env.high)).float())
        if sel.censored is not None:
            buf["cens"].append(sel.censored); buf["isd"].append(sel.is_draws)
            buf["iss"].append(sel.is_safe); buf["isl"].append(sel.is_logp_old)
            buf["lps"].append(torch.from_numpy(sel.log_p_safe).float())
        buf["amask"].append(torch.ones(N, dtype=torch.bool) if sel.actor_mask is None
                            else torch.from_numpy(sel.actor_mask))

    def _make_batch(self, buf, TN: int, lag: bool) -> Batch:
        """The PPO batch of the epoch: GAE advantages and returns (and the cost critic's for
        PPO-Lagrangian), the actor mask, the censored actions' importance draws."""
        p, A = self.cfg["ppo"], self.act_size
        S = lambda k: torch.stack(buf[k])
        adv, ret = gae(S("rew"), S("val"), S("nval"), S("done"), p["gamma"], p["lam"])
        batch = Batch(obs=S("obs").reshape(TN, -1), act=S("act").reshape(TN, A),
                      logp_old=S("logp").reshape(-1), adv=adv.reshape(-1), ret=ret.reshape(-1))
        amask = S("amask").reshape(-1)
        if not bool(amask.all()):
            batch.actor_mask = amask
        if lag:
            adv_c, ret_c = gae(S("cost"), S("cval"), S("ncval"), S("done"), p["gamma"], p["lam_c"])
            batch.adv_c, batch.ret_c = adv_c.reshape(-1), ret_c.reshape(-1)
        if buf["cens"]:
            K = buf["isd"][0].shape[1]
            batch.censored = S("cens").reshape(-1)
            batch.is_draws = S("isd").reshape(TN, K, A)
            batch.is_safe = S("iss").reshape(TN, K)
            batch.is_logp_old = S("isl").reshape(TN, K)
            batch.log_p_safe_old = S("lps").reshape(-1)
        return batch

    def _norm_only(self, x: np.ndarray) -> torch.Tensor:
        t = torch.from_numpy(x)
        return self.norm(t) if self.cfg["ppo"]["obs_norm"] else t.float()

    @staticmethod
    def _diag(diag, sel, active):
        diag["src"].append(sel.source)
        diag["viol"] += sel.violations
        diag["clip_broke"] = diag.get("clip_broke", 0) + sel.extra.get("clip_broke", 0)
        if "moved_unclipped_max" in sel.extra:
            diag["moved_unclipped_max"] = max(diag.get("moved_unclipped_max", 0.0),
                                              sel.extra["moved_unclipped_max"])
        if sel.microseconds is not None:
            diag["us"].append(sel.microseconds)
        if sel.safe_mass_lo is not None:
            diag["lo"].append(sel.safe_mass_lo); diag["hi"].append(sel.safe_mass_hi)
        if sel.moved is not None:
            diag["moved"].append(sel.moved)

    @staticmethod
    def _diag_summary(diag, active, n) -> dict:
        src = np.concatenate(diag["src"])
        out = {"layer_active": bool(active), "layer_violations": int(diag["viol"]),
               "linear_clip_broke": int(diag.get("clip_broke", 0)),
               "linear_moved_unclipped_max": float(diag.get("moved_unclipped_max", 0.0))}
        for code, name in SOURCE_NAMES.items():
            out[f"frac_{name}"] = float((src == code).mean())
        if diag["us"]:
            us = np.concatenate(diag["us"])
            out["us_median"], out["us_p99"] = float(np.median(us)), float(np.percentile(us, 99))
            out["us_max"] = float(us.max())
        if diag["lo"]:
            lo, hi = np.concatenate(diag["lo"]), np.concatenate(diag["hi"])
            ok = src == SRC_CENSORED
            mid = 0.5 * (lo + hi)
            out["safe_mass_hist_bins"] = SAFE_MASS_BINS
            out["safe_mass_hist"] = np.histogram(mid, bins=SAFE_MASS_BINS)[0].tolist()
            out["safe_mass_quantiles"] = {str(q): float(np.quantile(mid, q)) for q in (0.01, 0.1, 0.5, 0.9)}
            out["safe_mass_width_median"] = float(np.median(hi - lo))
            del ok
        if diag["moved"]:
            mv = np.concatenate(diag["moved"])
            out["moved_mean"], out["moved_median"] = float(mv.mean()), float(np.median(mv))
            out["moved_p99"] = float(np.percentile(mv, 99))
        return out


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, torch.Tensor):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o)}")
