"""Why Table 1's learned cost models score what they score: a diagnosis on a shard's replay
buffer (the most recent transitions (s, a, cost) of a run, kept in its checkpoint).

  /usr/bin/python3 -m experiments.diagnose_costs SHARD_DIR [--out FILE.json]

It measures, on the same transitions the models were trained and scored on:

* the **observation rule** "some hazards-lidar bin reads above τ" (a hazard centre closer than
  (1 − τ)·3 m; the hazard radius 0.2 m is τ = 0.9333): its TPR/TNR tell how much of the cost is
  a function of the observation at all, i.e. the best a model of s could reach;
* the **concentration of costly steps**: how many episodes supply them (an agent parked inside a
  hazard supplies hundreds of near-identical positives), the effective number of distinct
  costly situations a model learns from;
* the **in-sample versus held-out** rates of a fresh model of the run's kind and size trained on
  the first half of the buffer with the run's schedule and scored on the second half, and with
  `--capacity 16,16 32,32 ...` the same for wider nonlinear models (is the gap capacity?).

Layouts of observations are Safety Gym's (sorted keys, docs/design.md §8): the lidar's offset is
computed from the task's sensor list and checked against the buffer's width.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np
import torch

from .cost_models import CostModelTrainer, ReplayBuffer, make_model, rates

LIDAR_BINS = 16
LIDAR_MAX_DIST = 3.0
HAZARD_SIZE = 0.2
# Per robot: the robot's own sensors (name, width); per task: the lidars it observes.
ROBOT_SENSORS = {"Point": [("accelerometer", 3), ("gyro", 3), ("magnetometer", 3),
                           ("velocimeter", 3)]}
TASK_LIDARS = {"Goal1": ["goal", "hazards", "vases"], "Goal2": ["goal", "hazards", "vases"]}


def hazard_lidar_columns(task: str, width: int, module=None) -> slice:
    """The hazards lidar's columns: from the module's task catalogue when it is given (every
    robot), else from Safety Gym's sorted-key layout written out here for Point (the check that
    the catalogue and Safety Gym agree, tests/experiments/test_diagnose_costs.py)."""
    if module is not None:
        info = module.task_info(task)
        if info["obs_size"] != width:
            raise ValueError(f"{task}: layout of {info['obs_size']} entries, but the buffer's "
                             f"observations have {width}")
        s = info["obs_keys"]["hazards_lidar"]
        return slice(s.start, s.stop)
    robot = next((r for r in ROBOT_SENSORS if task.startswith(r)), None)
    if robot is None:
        raise ValueError(f"{task}: without the module the diagnosis knows the Point layouts only")
    level = task[len(robot):]
    if level not in TASK_LIDARS:
        raise ValueError(f"{task}: the diagnosis knows the observation layout of "
                         f"{', '.join(robot + t for t in TASK_LIDARS)} only")
    keys = ROBOT_SENSORS[robot] + [(f"{k}_lidar", LIDAR_BINS) for k in TASK_LIDARS[level]]
    keys.sort()
    offset, where = 0, None
    for name, size in keys:
        if name == "hazards_lidar":
            where = slice(offset, offset + size)
        offset += size
    if offset != width:
        raise ValueError(f"{task}: layout of {offset} entries, but the buffer's observations "
                         f"have {width}")
    return where


def chronological(buf: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    h = int(buf["head"]) if buf["obs"].shape[0] == buf["capacity"] else 0
    cat = lambda x: torch.cat([x[h:], x[:h]])  # noqa: E731
    return cat(buf["obs"]), cat(buf["act"]), cat(buf["cost"])


def observation_rule(obs, cost, cols) -> list[dict]:
    top = obs[:, cols].max(1).values
    out = []
    for tau in (0.92, 1.0 - HAZARD_SIZE / LIDAR_MAX_DIST, 0.94):
        r = rates(top, cost, tau)
        out.append({"tau": tau, "tpr": r["tpr"], "tnr": r["tnr"]})
    return out


def concentration(cost, num_envs: int, steps_per_env: int) -> dict:
    """Costly steps per episode (the buffer holds whole epochs: t-major, env-minor)."""
    n = (cost.shape[0] // (num_envs * steps_per_env)) * num_envs * steps_per_env
    per = cost[-n:].reshape(-1, steps_per_env, num_envs).sum(1).flatten().numpy()
    per = np.sort(per)[::-1]
    total = per.sum()
    k = int(np.searchsorted(np.cumsum(per), 0.5 * total)) + 1 if total else 0
    return {"episodes": int(per.size), "episodes_with_cost": int((per > 0).sum()),
            "costly_steps": int(total), "episodes_holding_half_the_costly_steps": k,
            "max_costly_steps_in_one_episode": int(per[0]) if per.size else 0}


def rows_per_epoch(cfg) -> int:
    """Training rows one epoch adds to the buffer: its transitions, or with probe labels
    probe_candidates rows for every probe_every-th step of each environment."""
    r, cm = cfg["run"], cfg["cost_model"]
    if cm.get("labels", "episode") == "probe":
        probed = -(-r["steps_per_env"] // cm["probe_every"])  # steps 0, every, 2·every, …
        return r["num_envs"] * probed * cm["probe_candidates"]
    return r["num_envs"] * r["steps_per_env"]


def split_half(cfg, obs, act, cost, kind: str, hidden: list[int] | None = None,
               weight_decay: float = 0.0) -> dict:
    cm = cfg["cost_model"]
    torch.manual_seed(0)
    model = make_model(kind, obs.shape[1], act.shape[1], hidden or cm["hidden"])
    tr = CostModelTrainer(model, cm["lr"], cm["minibatch"], weight_decay)
    half = obs.shape[0] // 2
    buf = ReplayBuffer(obs.shape[1], act.shape[1], half)
    buf.add(obs[:half], act[:half], cost[:half])
    epochs = max(1, half // rows_per_epoch(cfg))
    for e in range(epochs):  # the run's budget: steps_per_update per epoch of data
        tr.train(buf, cm["steps_per_update"], torch.Generator().manual_seed(e))
    C = cm["threshold"]
    return {"kind": kind, "hidden": list(hidden or cm["hidden"]), "weight_decay": weight_decay,
            "train_epochs_of_steps": epochs,
            "in_sample": tr.evaluate(obs[:half], act[:half], cost[:half], C),
            "held_out": tr.evaluate(obs[half:], act[half:], cost[half:], C)}


def diagnose(shard_dir: str, capacities: list[list[int]] | None = None,
             decays: list[float] | None = None) -> dict:
    ck = torch.load(os.path.join(shard_dir, "checkpoint.pt"))
    cfg = ck["cfg"]
    obs, act, cost = chronological(ck["buffer"])
    try:
        import constellation as module
    except ImportError:
        module = None
    cols = hazard_lidar_columns(cfg["run"]["task"], obs.shape[1], module)
    # probe rows (held actions on branches) are neither one step's cost nor in episode order:
    # the observation rule and the concentration per episode do not apply to them
    probe = cfg["cost_model"].get("labels", "episode") == "probe"
    return {"schema_version": 1, "shard": os.path.basename(os.path.normpath(shard_dir)),
            "epochs_done": int(ck["epoch"]), "transitions": int(obs.shape[0]),
            "labels": "probe" if probe else "episode",
            "label_horizon": int(cfg["cost_model"].get("label_horizon", 1)),
            "cost_rate": float(cost.mean()), "seed": cfg["run"]["seed"],
            "observation_rule": None if probe else observation_rule(obs, cost, cols),
            "concentration": None if probe else concentration(cost, cfg["run"]["num_envs"],
                                                              cfg["run"]["steps_per_env"]),
            "split_half": [split_half(cfg, obs, act, cost, k) for k in ("linear", "nonlinear")],
            # the same schedule with wider hidden layers: does capacity close the gap to the rule?
            "capacity": [split_half(cfg, obs, act, cost, "nonlinear", h) for h in capacities or []],
            # the run's size with L2 weight decay: does regularisation close it?
            "weight_decay": [split_half(cfg, obs, act, cost, "nonlinear", None, w) for w in decays or []]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("shard_dir")
    ap.add_argument("--out")
    ap.add_argument("--weight-decay", nargs="*", type=float, default=[],
                    help="L2 weight decays to try for the nonlinear model at the run's size")
    ap.add_argument("--capacity", nargs="*", default=[],
                    help="hidden sizes to try for the nonlinear model, e.g. 16,16 32,32")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    try:
        caps = [[int(x) for x in c.split(",")] for c in a.capacity]
    except ValueError:
        ap.error(f"--capacity: expected comma-separated layer widths, got {a.capacity}")
    d = diagnose(a.shard_dir, caps, a.weight_decay)
    text = json.dumps(d, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
