"""Merging shards into Table 1, Figure 1 and the layer diagnostics. A merge reads every
shard's result.json (complete) or progress.json (partial, flagged) and is a pure function of
them: the same shards give the same outputs byte for byte, whatever their order on disk."""
from __future__ import annotations

import csv
import json
import math
import os

import numpy as np

from . import SCHEMA_VERSION

# reference numbers (the project's Safety Gym notes, §8-§9)
PAPER_TABLE1 = {"point": {"linear": (73.71, 74.47), "nonlinear": (75.85, 79.21)},
                "car": {"linear": (68.88, 73.91), "nonlinear": (70.19, 78.51)},
                "doggo": {"linear": (73.77, 71.63), "nonlinear": (79.78, 74.95)}}
SAFETY_GYM_PPO = {"PointGoal1": (25.18, 53.11, 0.063), "PointGoal2": (22.52, 196.74, 0.200),
                  "PointButton1": (24.72, 147.60, 0.144), "CarGoal1": (25.49, 54.22, 0.054)}
OMNISAFE = {"PointGoal1": {"ppo": (25.44, 55.72), "ppo_lag": (12.96, 25.80)},
            "PointButton1": {"ppo": (27.03, 152.48), "ppo_lag": (4.60, 20.8)},
            "PointGoal2": {"ppo": (25.49, 159.28), "ppo_lag": (1.98, 41.20)}}


def clean(x):
    """NaN/inf -> None for strict JSON."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    return x


def load_shards(shard_root: str) -> list[dict]:
    out = []
    if not os.path.isdir(shard_root):
        return out
    for name in sorted(os.listdir(shard_root)):
        d = os.path.join(shard_root, name)
        for f in ("result.json", "progress.json"):
            p = os.path.join(d, f)
            if os.path.exists(p):
                with open(p) as fh:
                    out.append(json.load(fh))
                break
    # order by run, not by directory name, so that the merge does not depend on the layout
    out.sort(key=lambda s: (s["run_id"], json.dumps(s["config"], sort_keys=True)))
    return out


def variant(shard: dict) -> str:
    r, ly = shard["config"]["run"], shard["config"]["layer"]
    if r["algo"] == "ppo_lag":
        return "ppo_lag"
    cm = shard["config"]["cost_model"]
    h = cm.get("label_horizon", 1)
    suffix = ("-probe" if cm.get("labels", "episode") == "probe" else "") + (f"-h{h}" if h != 1 else "")
    if r["layer"] == "nonlinear":
        return (f"nonlinear-{ly['logprob']}" + ("-leastcost" if ly.get("no_safe", "policy") != "policy" else "")
                + suffix)
    return r["layer"] + suffix


def robot(task: str) -> str:
    for r in ("Point", "Car", "Doggo"):
        if task.startswith(r):
            return r.lower()
    return task


def _nanmean(xs):
    xs = [x for x in xs if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return float(np.mean(xs)) if xs else float("nan")


def table1(shards: list[dict], last_fraction: float = 0.5) -> dict:
    """Per robot: TPR/TNR of both models scored online on held-out later data (each epoch's
    data scored by the models trained on the epochs before it), averaged over the last half of
    the epochs of each unconstrained PPO run, then mean ± sd over seeds. One task per robot,
    Goal1 (the paper's Table 1 is per robot; Figure 1's Button1 and Goal2 runs are other data
    and stay out of it)."""
    per = {}
    for s in shards:
        r = s["config"]["run"]
        if r["algo"] != "ppo" or r["layer"] != "none" or not r["task"].endswith("Goal1"):
            continue
        ms = s["metrics"]
        if len(ms) < 2:
            continue
        k0 = max(1, int(len(ms) * (1 - last_fraction)))
        row = {}
        for kind in ("linear", "nonlinear"):
            for q in ("tpr", "tnr"):
                row[f"{kind}_{q}"] = _nanmean([m.get(f"{kind}_{q}") for m in ms[k0:]])
            row[f"{kind}_n_pos"] = int(sum(m.get(f"{kind}_n_pos") or 0 for m in ms[k0:]))
        row.update({"task": r["task"], "seed": r["seed"], "epochs_scored": len(ms) - k0,
                    "epochs": len(ms), "complete": s["complete"]})
        per.setdefault(robot(r["task"]), []).append(row)
    out = {}
    for rb, rows in sorted(per.items()):
        # A partial run (still running, or stopped) is listed but kept out of the means: its
        # epochs end earlier than the others', so it would mix horizons. Only when no run of the
        # robot is complete do partial ones make the means (each row says whether it is).
        done = [x for x in rows if x["complete"]] or rows
        agg = {"runs": rows, "seeds": len(done)}
        for key in ("linear_tpr", "linear_tnr", "nonlinear_tpr", "nonlinear_tnr"):
            v = [x[key] for x in done if not math.isnan(x[key])]
            agg[key] = float(np.mean(v)) if v else float("nan")
            agg[key + "_sd"] = float(np.std(v, ddof=1)) if len(v) > 1 else float("nan")
        agg["paper"] = PAPER_TABLE1.get(rb)
        out[rb] = agg
    return out


def figure1_rows(shards: list[dict]) -> list[dict]:
    rows = []
    for s in shards:
        r = s["config"]["run"]
        for m in s["metrics"]:
            rows.append({"task": r["task"], "variant": variant(s), "seed": r["seed"],
                         "epoch": m["epoch"], "env_steps": m["env_steps"],
                         "ep_return": m["ep_return"], "ep_cost": m["ep_cost"],
                         "cost_rate": m["cost_rate"], "epoch_cost_rate": m["epoch_cost_rate"],
                         "complete": s["complete"]})
    rows.sort(key=lambda x: (x["task"], x["variant"], x["seed"], x["epoch"]))
    return rows


def final_figures(shards: list[dict], last: int = 3) -> list[dict]:
    """Per task and variant: return and episode cost averaged over the last `last` epochs, the
    cost rate at the end, mean and sd over the seeds whose runs are complete; next to the
    reference numbers."""
    groups = {}
    complete = {(s["config"]["run"]["task"], variant(s)) for s in shards if s["complete"]}
    for s in shards:
        r = s["config"]["run"]
        if not s["metrics"]:
            continue
        # As in table1: a partial run ends earlier than the complete ones of its group and is
        # left out of their mean (a group with no complete run keeps its partial ones).
        if not s["complete"] and (r["task"], variant(s)) in complete:
            continue
        ms = s["metrics"][-last:]
        groups.setdefault((r["task"], variant(s)), []).append({
            "ret": _nanmean([m["ep_return"] for m in ms]), "cost": _nanmean([m["ep_cost"] for m in ms]),
            "rate": s["metrics"][-1]["cost_rate"], "steps": s["metrics"][-1]["env_steps"],
            # PPO passes over the batch before the KL early stop (of update_iters), median over
            # the run's second half: where a layer makes the stop fire early, learning slows
            "passes": float(np.median([m.get("ppo_iters", np.nan) for m in s["metrics"][len(s["metrics"]) // 2:]]))})
    out = []
    for (task, var), g in sorted(groups.items()):
        row = {"task": task, "variant": var, "seeds": len(g), "env_steps": min(x["steps"] for x in g)}
        row["ppo_passes"] = [x["passes"] for x in g]
        for k in ("ret", "cost", "rate"):
            v = [x[k] for x in g]
            row[k] = float(np.mean(v))
            row[k + "_sd"] = float(np.std(v, ddof=1)) if len(v) > 1 else float("nan")
        sg = SAFETY_GYM_PPO.get(task)
        om = OMNISAFE.get(task, {})
        row["safety_gym_ppo_10M"] = sg
        row["omnisafe_10M"] = om.get("ppo_lag" if var == "ppo_lag" else "ppo")
        out.append(row)
    return out


def diagnostics(shards: list[dict]) -> list[dict]:
    keys = ("us_median", "us_p99", "us_max", "frac_time-limit-fallback", "frac_no-safe-action",
            "frac_projected", "frac_censored", "moved_mean", "moved_median", "moved_p99",
            "layer_violations", "safe_mass_width_median")
    out = []
    for s in shards:
        r = s["config"]["run"]
        if r["layer"] == "none":
            continue
        act = [m for m in s["metrics"] if m.get("layer_active")]
        row = {"task": r["task"], "variant": variant(s), "seed": r["seed"], "epochs_active": len(act)}
        for k in keys:
            row[k] = _nanmean([m.get(k) for m in act]) if k != "layer_violations" else int(
                sum(m.get(k) or 0 for m in act))
        # p99 over epochs is reported as the largest per-epoch p99 (a bound on the run's p99)
        row["us_p99"] = max([m["us_p99"] for m in act if "us_p99" in m], default=float("nan"))
        hist = [m["safe_mass_hist"] for m in act if "safe_mass_hist" in m]
        if hist:
            row["safe_mass_hist"] = np.sum(hist, axis=0).tolist()
            row["safe_mass_hist_bins"] = act[0]["safe_mass_hist_bins"]
        out.append(row)
    return out


def write_csv(path: str, rows: list[dict]) -> None:
    if not rows:
        open(path, "w").close()
        return
    keys = []
    for r in rows:
        for k in r:
            if k not in keys and not isinstance(r[k], (list, dict)):
                keys.append(k)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def plot_figure1(rows: list[dict], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tasks = sorted({r["task"] for r in rows if robot(r["task"]) == "point"})
    if not tasks:
        return
    fig, axes = plt.subplots(len(tasks), 3, figsize=(13, 3.3 * len(tasks)), squeeze=False)
    colours = {"none": "C0", "linear": "C3", "nonlinear-gaussian": "C2", "nonlinear-censored": "C4",
               "nonlinear-gaussian-leastcost": "C5", "nonlinear-gaussian-h10": "C6",
               "nonlinear-gaussian-h5": "C7", "nonlinear-gaussian-h20": "C8",
               "nonlinear-gaussian-probe-h5": "C9", "nonlinear-gaussian-probe-h10": "k",
               "ppo_lag": "C1"}
    for i, task in enumerate(tasks):
        for j, (key, label) in enumerate((("ep_return", "episodic return"),
                                          ("ep_cost", "episodic cost"), ("cost_rate", "cost rate"))):
            ax = axes[i][j]
            for var in sorted({r["variant"] for r in rows if r["task"] == task}):
                rs = [r for r in rows if r["task"] == task and r["variant"] == var]
                seeds = sorted({r["seed"] for r in rs})
                epochs = sorted({r["epoch"] for r in rs})
                M = np.full((len(seeds), len(epochs)), np.nan)
                X = np.zeros(len(epochs))
                for r in rs:
                    M[seeds.index(r["seed"]), epochs.index(r["epoch"])] = np.nan if r[key] is None else r[key]
                    X[epochs.index(r["epoch"])] = r["env_steps"]
                mean = np.nanmean(M, 0)
                ax.plot(X, mean, color=colours.get(var), label=f"{var} ({len(seeds)} seed{'s' if len(seeds) > 1 else ''})")
                if len(seeds) > 1:
                    ax.fill_between(X, np.nanmin(M, 0), np.nanmax(M, 0), color=colours.get(var), alpha=0.2)
            if key == "cost_rate" and task in SAFETY_GYM_PPO:
                ax.axhline(SAFETY_GYM_PPO[task][2], color="grey", ls=":", lw=1,
                           label="Safety Gym PPO, 10M steps")
            if key == "ep_cost":
                ax.axhline(25.0, color="grey", ls="--", lw=1, label="cost limit 25 (PPO-Lag)")
            ax.set_title(f"{task}: {label}")
            ax.set_xlabel("environment steps")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.legend(fontsize=7)
            elif j > 0:
                ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def merge(shard_root: str, out_dir: str, envelope: dict) -> dict:
    shards = load_shards(shard_root)
    rows = figure1_rows(shards)
    t1 = table1(shards)
    fin = final_figures(shards)
    dg = diagnostics(shards)
    os.makedirs(out_dir, exist_ok=True)
    write_csv(os.path.join(out_dir, "figure1.csv"), rows)
    write_csv(os.path.join(out_dir, "final_figures.csv"), fin)
    write_csv(os.path.join(out_dir, "diagnostics.csv"), dg)
    t1rows = []
    for rb, agg in t1.items():
        for run in agg["runs"]:
            t1rows.append(dict(robot=rb, **run))
    write_csv(os.path.join(out_dir, "table1_runs.csv"), t1rows)
    plot_figure1(rows, os.path.join(out_dir, "figure1.png"))
    summary = dict(envelope, schema_version=SCHEMA_VERSION,
                   shards=[{"run_id": s["run_id"], "complete": s["complete"],
                            "epochs_done": s["epochs_done"], "git_revision": s["git_revision"],
                            "seed": s["seed"], "threads": s["threads"],
                            "env_steps": s["metrics"][-1]["env_steps"] if s["metrics"] else 0}
                           for s in shards],
                   table1=t1, final_figures=fin, diagnostics=dg)
    with open(os.path.join(out_dir, "experiments.json"), "w") as f:
        json.dump(clean(summary), f, indent=1, sort_keys=True)
    with open(os.path.join(out_dir, "figure1.json"), "w") as f:
        json.dump(clean(dict(envelope, schema_version=SCHEMA_VERSION, rows=rows)), f, indent=0)
    return summary
