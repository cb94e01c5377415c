"""Whole runs on Safety Gym tasks through the module (needs_module): reproducibility from the
seed, resume after a kill, and (slow) PPO beating a random policy on PointGoal0."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from experiments.config import load_config
from experiments.runner import Trainer

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
TIMING = ("cpu_s", "time_collect_s", "time_ppo_s", "time_cost_model_s", "steps_per_s_collect",
          "steps_per_s_total", "us_median", "us_p99", "us_max")


def small_cfg(layer="none", algo="ppo", epochs=3, logprob="gaussian", task="PointGoal1"):
    return load_config(overrides={
        "run": {"task": task, "layer": layer, "algo": algo, "epochs": epochs, "num_envs": 2,
                "steps_per_env": 250, "seed": 7},
        "ppo": {"update_iters": 3, "minibatch": 250},
        "cost_model": {"steps_per_update": 30, "buffer_size": 5000},
        "layer": {"time_limit_ms": 0.0, "logprob": logprob, "is_samples": 4}})


def strip(metrics):
    return [{k: v for k, v in m.items() if k not in TIMING} for m in metrics]


def params(t):
    return torch.cat([p.detach().flatten() for p in t.agent.actor.parameters()] +
                     [p.detach().flatten() for m in t.models.values() for p in m.model.parameters()])


def same(a, b):
    return (np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)
            if not isinstance(a, (dict, list, str)) else a == b)


def assert_same_metrics(m1, m2):
    assert len(m1) == len(m2)
    for x, y in zip(strip(m1), strip(m2)):
        assert x.keys() == y.keys()
        for k in x:
            if isinstance(x[k], float) or isinstance(y[k], float):
                assert same(x[k], y[k]), (k, x[k], y[k])
            else:
                assert x[k] == y[k], (k, x[k], y[k])


@pytest.mark.parametrize("layer,algo,logprob", [("none", "ppo_lag", "gaussian"), ("linear", "ppo", "gaussian"),
                                                ("nonlinear", "ppo", "censored")])
def test_runs_are_reproducible_from_their_seed(cx, tmp_path, layer, algo, logprob):
    cfg = small_cfg(layer, algo, epochs=2, logprob=logprob)
    a = Trainer(cfg, str(tmp_path / "a"), cx)
    ra = a.run()
    b = Trainer(cfg, str(tmp_path / "b"), cx)
    rb = b.run()
    assert_same_metrics(ra["metrics"], rb["metrics"])
    assert torch.equal(params(a), params(b))
    if layer != "none":
        assert all(m["layer_violations"] == 0 for m in ra["metrics"])


@pytest.mark.parametrize("layer", ["none", "nonlinear"])
def test_killed_run_resumes_with_identical_results(cx, tmp_path, layer):
    cfg = small_cfg(layer, epochs=3)
    whole = Trainer(cfg, str(tmp_path / "whole"), cx)
    rw = whole.run()
    part = Trainer(cfg, str(tmp_path / "part"), cx)
    part.run(stop_after=1)                  # stops after epoch 0's checkpoint, as a kill would
    assert not os.path.exists(tmp_path / "part" / "result.json")
    resumed = Trainer(cfg, str(tmp_path / "part"), cx)   # a fresh process's state
    rr = resumed.run()
    assert_same_metrics(rw["metrics"], rr["metrics"])
    assert torch.equal(params(whole), params(resumed))
    assert torch.equal(whole.norm.mean, resumed.norm.mean)


@pytest.mark.slow
def test_sigkill_mid_epoch_then_resume(cx, tmp_path):
    """A real SIGKILL during epoch 1 of a CLI run; the rerun finishes with the same metrics as
    an uninterrupted run."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    base = [sys.executable, "-m", "experiments.cli", "run", "--task", "PointGoal1", "--layer",
            "nonlinear", "--epochs", "3", "--envs", "2", "--seed", "4"]
    ref = subprocess.run(base + ["--shard-dir", str(tmp_path / "ref")], cwd=ROOT, env=env,
                         capture_output=True, text=True)
    assert ref.returncode == 0, ref.stderr
    p = subprocess.Popen(base + ["--shard-dir", str(tmp_path / "k")], cwd=ROOT, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ck = tmp_path / "k" / "checkpoint.pt"
    while not ck.exists() and p.poll() is None:
        time.sleep(0.2)
    time.sleep(1.0)
    p.send_signal(signal.SIGKILL)
    p.wait()
    r2 = subprocess.run(base + ["--shard-dir", str(tmp_path / "k")], cwd=ROOT, env=env,
                        capture_output=True, text=True)
    assert r2.returncode == 0, r2.stderr
    import json
    a = json.load(open(tmp_path / "ref" / "result.json"))
    b = json.load(open(tmp_path / "k" / "result.json"))
    assert_same_metrics(a["metrics"], b["metrics"])


@pytest.mark.slow
def test_ppo_improves_on_a_random_policy_on_pointgoal0(cx, tmp_path):
    """Fixed seed 0. Random policy: uniform actions on the box, 8 episodes of PointGoal0. PPO:
    OmniSafe settings on 8 envs x 1000 steps per epoch; passes when the mean return of the last
    epoch's 8 episodes exceeds the random policy's mean by 3 pooled standard errors. See the
    report for the measured margin and the stated false-failure probability."""
    rng = np.random.default_rng(0)
    env = cx.VecEnv("PointGoal0", 8, 12345)
    env.reset()
    ret = np.zeros(8)
    for _ in range(1000):
        out = env.step(rng.uniform(-1, 1, size=(8, 2)))
        ret += np.asarray(out[1])
    cfg = load_config(overrides={"run": {"task": "PointGoal0", "epochs": 12, "num_envs": 8, "seed": 0},
                                 "cost_model": {"train_both": False}})
    t = Trainer(cfg, str(tmp_path / "g0"), cx)
    res = t.run()
    last = res["metrics"][-1]
    se = np.sqrt(ret.var(ddof=1) / 8 + last["ep_return_sd"] ** 2 / 8)
    print(f"PointGoal0: random {ret.mean():.3f}, PPO epoch 11 {last['ep_return']:.3f}, pooled SE "
          f"{se:.3f}, margin {(last['ep_return'] - ret.mean()) / se:.1f} SE")
    assert last["ep_return"] > ret.mean() + 3 * se, (last["ep_return"], ret.mean(), se)


def test_label_horizon_trains_on_window_labels_and_resumes_old_checkpoints(cx, tmp_path):
    from experiments.cost_models import horizon_labels
    runs = {}
    for h in (1, 25):
        cfg = small_cfg("nonlinear", epochs=1, task="PointGoal2")
        cfg["run"]["steps_per_env"] = 1000
        cfg["cost_model"]["label_horizon"] = h
        runs[h] = Trainer(cfg, str(tmp_path / f"h{h}"), cx)
        # a fixture policy that drives on a wide curve, so that the epoch meets hazards
        last = [m for m in runs[h].agent.actor.mu.modules() if isinstance(m, torch.nn.Linear)][-1]
        with torch.no_grad():
            last.bias.copy_(torch.tensor([1.0, 0.1]))
        runs[h].run()
    # the same seed and first epoch (the layer acts from the first model update on): the same
    # trajectory, so the buffer of h = 25 holds the window labels of the costs h = 1 stored
    c1 = runs[1].buffer.state_dict()["cost"].numpy().reshape(1000, 2)
    ch = runs[25].buffer.state_dict()["cost"].numpy().reshape(1000, 2)
    assert c1.sum() > 0  # the epoch met costs: the comparison is not all zeros
    np.testing.assert_array_equal(ch, horizon_labels(c1, np.zeros_like(c1, bool), 25))
    assert ch.sum() > c1.sum()
    # a checkpoint written before label_horizon existed resumes under the default
    path = tmp_path / "h1" / "checkpoint.pt"
    ck = torch.load(path)
    del ck["cfg"]["cost_model"]["label_horizon"]
    torch.save(ck, path)
    assert Trainer(runs[1].cfg, str(tmp_path / "h1"), cx).try_resume()


def test_probe_labels_are_the_costs_of_held_actions_and_leave_the_rollout_alone(cx, tmp_path):
    from experiments.runner import derive_seed
    k, every, h = 4, 2, 10
    runs = {}
    for labels in ("episode", "probe"):
        cfg = small_cfg("nonlinear", epochs=1, task="PointGoal2")
        cfg["run"]["steps_per_env"] = 1000
        cfg["cost_model"].update(labels=labels, label_horizon=h, probe_candidates=k, probe_every=every)
        runs[labels] = Trainer(cfg, str(tmp_path / labels), cx)
        last = [m for m in runs[labels].agent.actor.mu.modules() if isinstance(m, torch.nn.Linear)][-1]
        with torch.no_grad():  # drive on a wide curve, so that the epoch meets hazards
            last.bias.copy_(torch.tensor([1.0, 0.1]))
        runs[labels].run()
    ep, pr = runs["episode"].metrics[0], runs["probe"].metrics[0]
    # branches do not move the real rollout: the same episodes, bit for bit
    for key in ("ep_return", "ep_cost", "reward_sum", "epoch_cost_rate", "episodes"):
        assert ep[key] == pr[key], key
    assert ep["ep_cost"] > 0
    steps = np.arange(0, 1000, every)
    n = 2
    assert pr["probe_rows"] == len(steps) * n * k
    eb, pb = runs["episode"].buffer.state_dict(), runs["probe"].buffer.state_dict()
    act = eb["act"].numpy().reshape(1000, n, -1)
    pact = pb["act"].numpy().reshape(len(steps), n, k, -1)
    pobs = pb["obs"].numpy().reshape(len(steps), n, k, -1)
    lab = pb["cost"].numpy().reshape(len(steps), n, k)
    np.testing.assert_array_equal(pact[:, :, 0], act[steps])  # candidate 0 = the executed action
    np.testing.assert_array_equal(pobs[:, :, 0], eb["obs"].numpy().reshape(1000, n, -1)[steps])
    assert np.all(np.abs(pact) <= 1.0)
    assert 0 < lab.mean() < 1
    # against twins that really hold the candidate: replay the executed actions to step t, then
    # hold candidate j for h steps (a fresh batch per check, no snapshots involved)
    # every candidate of two states where the held action decides (mixed labels), and a few
    # all-clear ones
    mixed = [(s, i) for s, i in zip(*np.nonzero((lab[:-2].min(-1) == 0) & (lab[:-2].max(-1) == 1)))]
    clear = [(s, i) for s, i in zip(*np.nonzero(lab[:-2].max(-1) == 0))]
    assert len(mixed) >= 2 and len(clear) >= 2
    checks = [(s, i, j) for s, i in mixed[:1] + mixed[-1:] for j in range(k)]
    checks += [(s, i, 0) for s, i in clear[::len(clear) // 2][:2]]
    for s, i, j in checks:
        twin = cx.VecEnv("PointGoal2", n, derive_seed(7, "env", 0), num_threads=1)
        twin.reset()
        for t in range(steps[s]):
            twin.step(np.ascontiguousarray(act[t], dtype=np.float64))
        a = np.ascontiguousarray(act[steps[s]], dtype=np.float64)
        a[i] = pact[s, i, j]
        total = 0.0
        for _ in range(h):
            out = twin.step(a)
            total += float(np.asarray(out[2])[i])
        assert (total > 0) == bool(lab[s, i, j]), (s, i, j, total)
