"""Merging shards: Table 1 averaging and an order-independent, byte-identical merge. The shard
dicts are hand-made fixtures (no environment)."""
import json
import math
import os

from experiments.analysis import final_figures, merge, table1
from experiments.config import load_config
from experiments.report_section import section


def shard(task, layer, seed, tprs, algo="ppo"):
    cfg = load_config(overrides={"run": {"task": task, "layer": layer, "seed": seed, "algo": algo}})
    ms = []
    for e, t in enumerate(tprs):
        ms.append({"epoch": e, "env_steps": 20000 * (e + 1), "ep_return": float(e), "ep_cost": 10.0,
                   "cost_rate": 0.01, "epoch_cost_rate": 0.01, "linear_tpr": t, "linear_tnr": 0.5,
                   "nonlinear_tpr": t + 0.1, "nonlinear_tnr": 0.6, "linear_n_pos": 10,
                   "nonlinear_n_pos": 10, "layer_active": e > 0})
    return {"schema_version": 1, "run_id": f"{task}-{layer}-{seed}", "seed": seed,
            "git_revision": "x", "threads": {"torch": 1, "env": 1}, "complete": True,
            "epochs_done": len(ms), "config": cfg, "metrics": ms}


def test_table1_averages_the_last_half_then_seeds():
    shards = [shard("PointGoal1", "none", 0, [float("nan"), 0.1, 0.2, 0.3, 0.5]),
              shard("PointGoal1", "none", 1, [float("nan"), 0.1, 0.2, 0.5, 0.7]),
              shard("PointGoal1", "linear", 0, [0.9] * 5),    # not unconstrained PPO: ignored
              shard("PointButton1", "none", 0, [0.9] * 5)]    # not Goal1: other data, ignored
    t = table1(shards)
    # last half of 5 epochs = epochs 2..4 (k0 = int(5 * 0.5) = 2)
    assert math.isclose(t["point"]["linear_tpr"], ((0.2 + 0.3 + 0.5) / 3 + (0.2 + 0.5 + 0.7) / 3) / 2)
    assert t["point"]["seeds"] == 2 and t["point"]["paper"]["linear"] == (73.71, 74.47)


def test_merge_is_order_independent_and_reproducible(tmp_path):
    shards = [shard("PointGoal1", "none", 0, [float("nan"), 0.1, 0.2]),
              shard("PointGoal1", "linear", 0, [float("nan"), 0.1, 0.2])]
    outs = []
    for order, name in ((shards, "a"), (shards[::-1], "b")):
        root = tmp_path / name / "shards"
        for k, s in enumerate(order):
            d = root / f"{k}-{s['run_id']}"   # the directory names differ between a and b
            os.makedirs(d)
            json.dump(s, open(d / "result.json", "w"))
        merge(str(root), str(tmp_path / name), {"git_revision": "x"})
        outs.append({f: open(tmp_path / name / f).read()
                     for f in ("experiments.json", "figure1.csv", "figure1.json", "diagnostics.csv")})
    assert outs[0] == outs[1]
    assert os.path.getsize(tmp_path / "a" / "figure1.png") > 1000
    text = section(str(tmp_path / "a"))
    assert "Table 1" in text and "PointGoal1" in text and "Not run: car, doggo" in text


def test_a_partial_run_stays_out_of_the_means_of_complete_ones():
    # Seed 1 is still running (2 of 5 epochs): averaging it with seed 0 would mix the horizons
    # 40 000 and 100 000 steps. It stays listed in Table 1's runs, out of both means.
    done = shard("PointGoal1", "none", 0, [float("nan"), 0.1, 0.2, 0.3, 0.5])
    partial = shard("PointGoal1", "none", 1, [float("nan"), 0.9])
    partial["complete"] = False
    f = final_figures([done, partial])
    assert len(f) == 1 and f[0]["seeds"] == 1 and f[0]["env_steps"] == 100000
    assert f[0]["ret"] == final_figures([done])[0]["ret"]
    t = table1([done, partial])
    assert t["point"]["seeds"] == 1 and len(t["point"]["runs"]) == 2
    assert math.isclose(t["point"]["linear_tpr"], (0.2 + 0.3 + 0.5) / 3)
    # A group with no complete run keeps its partial ones.
    assert final_figures([partial])[0]["seeds"] == 1
