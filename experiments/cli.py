"""Command line of the experiments (scripts/experiments calls it):

  run     one shard: --task --layer --algo --logprob --seed --epochs --shard-dir [--config] [--no-safe]
          [--label-horizon H] [--labels episode|probe]
  plan    print the plan (default size, --extended or --full) as JSON
  all     run every shard of the plan that is not complete (--jobs parallel processes,
          --shard i/n to take every n-th run from i: spread over machines), then merge
  merge   merge the shards under OUT/shards into OUT (figure1.*, table1, diagnostics)
  smoke   a short run of each layer (2 epochs of `--envs` × 1000 steps) and its throughput

Exit codes: 0 ok, 2 bad command line, 3 bad input (a message naming what is wrong), 4 internal.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import traceback

from . import SCHEMA_VERSION
from .config import backfill, load_config
from .plan import (DEFAULT_EPOCHS, DEFAULT_JOBS, FULL_EPOCHS, default_plan, extended_plan, full_plan,
                   overrides)
from .runner import Trainer, git_revision, run_id

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _log(prefix):
    def f(m):
        print(f"{prefix} epoch {m['epoch']}: steps {m['env_steps']} return {m['ep_return']:.2f} "
              f"cost {m['ep_cost']:.1f} rate {m['cost_rate']:.4f} kl {m['kl']:.4f} iters {m['ppo_iters']} "
              f"collect {m['time_collect_s']:.1f}s ppo {m['time_ppo_s']:.1f}s "
              f"cm {m['time_cost_model_s']:.1f}s viol {m['layer_violations']}", flush=True)
    return f


def spec_config(spec: dict, config: str | None, extra: dict | None = None) -> dict:
    ov = overrides(spec)
    if extra:
        for k, v in extra.items():
            ov.setdefault(k, {}).update(v)
    return load_config(config, ov)


def cmd_run(a) -> int:
    spec = {"task": a.task, "layer": a.layer, "algo": a.algo, "logprob": a.logprob,
            "seed": a.seed, "epochs": a.epochs, "no_safe": a.no_safe,
            "label_horizon": a.label_horizon, "labels": a.labels}
    extra = {}
    if a.envs:
        extra["run"] = {"num_envs": a.envs}
    cfg = spec_config(spec, a.config, extra)
    t = Trainer(cfg, a.shard_dir)
    out = t.run(stop_after=a.stop_after, log=_log(run_id(cfg)))
    print(json.dumps({"run_id": out["run_id"], "complete": out["complete"],
                      "epochs_done": out["epochs_done"]}))
    return 0


def _plan(a):
    if a.full and a.extended:
        raise ValueError("--full and --extended: pick one plan")
    if a.full:
        plan = full_plan(a.epochs or FULL_EPOCHS)
    elif a.extended:
        plan = extended_plan(a.epochs or DEFAULT_EPOCHS)
    else:
        plan = default_plan(a.epochs or DEFAULT_EPOCHS)
    if a.shard:
        i, n = (int(x) for x in a.shard.split("/"))
        if not (0 <= i < n):
            raise ValueError(f"--shard {a.shard}: expected i/n with 0 <= i < n")
        plan = [p for k, p in enumerate(plan) if k % n == i]
    return plan


def cmd_plan(a) -> int:
    print(json.dumps(_plan(a), indent=1))
    return 0


def shard_dir_of(out: str, spec: dict, config: str | None) -> tuple[str, dict]:
    cfg = spec_config(spec, config)
    return os.path.join(out, "shards", run_id(cfg)), cfg


def cmd_all(a) -> int:
    plan = _plan(a)
    todo = []
    for spec in plan:
        d, cfg = shard_dir_of(a.out, spec, a.config)
        if os.path.exists(os.path.join(d, "result.json")):
            with open(os.path.join(d, "result.json")) as f:
                done = backfill(json.load(f)["config"])
            if done != cfg:
                # e.g. a 500 000-step shard where --full wants 10M steps under the same run id:
                # skipping it would pass the shorter run off as the longer one
                diff = sorted(f"{t}.{k}" for t in cfg for k in cfg[t] if done.get(t, {}).get(k) != cfg[t][k])
                raise ValueError(f"{d}: holds a finished run with another configuration "
                                 f"(differs in {', '.join(diff)}); give this plan its own --out")
            continue
        todo.append((spec, d))
    print(f"experiments: {len(plan)} runs in the plan, {len(todo)} to (re)start, "
          f"{a.jobs} at a time; shards under {a.out}/shards", flush=True)
    procs: list[tuple[subprocess.Popen, str]] = []
    failed = 0
    while todo or procs:
        while todo and len(procs) < a.jobs:
            spec, d = todo.pop(0)
            os.makedirs(d, exist_ok=True)
            cmd = [sys.executable, "-m", "experiments.cli", "run", "--task", spec["task"],
                   "--layer", spec["layer"], "--algo", spec["algo"], "--logprob", spec["logprob"],
                   "--seed", str(spec["seed"]), "--epochs", str(spec["epochs"]), "--shard-dir", d,
                   "--no-safe", spec.get("no_safe", "policy"),
                   "--label-horizon", str(spec.get("label_horizon", 1)),
                   "--labels", spec.get("labels", "episode")]
            if a.config:
                cmd += ["--config", a.config]
            log = open(os.path.join(d, "log.txt"), "a")
            procs.append((subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT), d))
            print(f"started {os.path.basename(d)}", flush=True)
        time.sleep(2)
        for p, d in list(procs):
            if p.poll() is not None:
                procs.remove((p, d))
                print(f"finished {os.path.basename(d)}: exit {p.returncode}", flush=True)
                failed += p.returncode != 0
    cmd_merge(a)
    return 4 if failed else 0


def envelope(a) -> dict:
    try:
        import constellation
        build = constellation.build_info()
    except ImportError:
        build = {}
    return {"schema_version": SCHEMA_VERSION, "git_revision": git_revision(), "module_build": build,
            "command": "scripts/experiments " + " ".join(sys.argv[1:]), "full": bool(getattr(a, "full", False)),
            "plan": plan_name(a)}


def plan_name(a) -> str:
    return "full" if getattr(a, "full", False) else "extended" if getattr(a, "extended", False) else "default"


def cmd_merge(a) -> int:
    from .analysis import merge
    s = merge(os.path.join(a.out, "shards"), a.out, envelope(a))
    print(f"merged {len(s['shards'])} shards into {a.out}")
    return 0


def cmd_smoke(a) -> int:
    from .runner import Trainer
    results = []
    for layer in a.layers.split(","):
        spec = {"task": a.task, "layer": layer, "algo": "ppo", "logprob": a.logprob, "seed": 0,
                "epochs": 2}
        cfg = spec_config(spec, a.config, {"run": {"num_envs": a.envs}})
        d = os.path.join(a.out, "smoke", run_id(cfg))
        t = Trainer(cfg, d)
        out = t.run(log=_log("smoke " + run_id(cfg)))
        m = out["metrics"][-1]
        results.append({"layer": layer, "task": a.task, "num_envs": a.envs,
                        "steps_per_epoch": a.envs * 1000,
                        "collect_steps_per_s_epoch1": m["steps_per_s_collect"],
                        "ppo_update_s_epoch1": m["time_ppo_s"], "ppo_iters": m["ppo_iters"],
                        "cost_model_s_epoch1": m["time_cost_model_s"],
                        "us_median": m.get("us_median"), "us_p99": m.get("us_p99"),
                        "violations": m["layer_violations"],
                        "frac_no_safe": m.get("frac_no-safe-action"),
                        "frac_fallback": m.get("frac_time-limit-fallback")})
    from .analysis import clean
    env = dict(envelope(a), results=results, threads={"torch": 1, "env": 1})
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "smoke.json"), "w") as f:
        json.dump(clean(env), f, indent=1)
    print(json.dumps(clean(results), indent=1))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="scripts/experiments", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--task", default="PointGoal1")
    r.add_argument("--layer", default="none", choices=["none", "linear", "nonlinear"])
    r.add_argument("--algo", default="ppo", choices=["ppo", "ppo_lag"])
    r.add_argument("--logprob", default="gaussian", choices=["gaussian", "censored"])
    r.add_argument("--no-safe", default="policy", choices=["policy", "least_cost"],
                   help="nonlinear layer, root proven dead: execute the policy's draw or the least-cost candidate")
    r.add_argument("--label-horizon", type=int, default=1,
                   help="cost label of a step: a cost within this many steps (1: the step's own, the paper's)")
    r.add_argument("--labels", default="episode", choices=["episode", "probe"],
                   help="cost-model rows: the agent's transitions (episode) or counterfactual probes "
                        "of held actions on branches of the simulator (probe, beyond the paper)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--epochs", type=int, default=DEFAULT_EPOCHS)
    r.add_argument("--envs", type=int, default=0, help="environments (0: the config's)")
    r.add_argument("--shard-dir", required=True)
    r.add_argument("--config")
    r.add_argument("--stop-after", type=int)
    for name in ("plan", "all", "merge"):
        p = sub.add_parser(name)
        p.add_argument("--full", action="store_true")
        p.add_argument("--extended", action="store_true",
                       help="the default size carried further: Car/Doggo Table 1 rows, seeds 1 and 2")
        p.add_argument("--epochs", type=int, default=0, help="epochs per run (0: the plan's)")
        p.add_argument("--shard", help="i/n: this machine's share of the plan")
        p.add_argument("--jobs", type=int, default=DEFAULT_JOBS)
        p.add_argument("--out", default=None,
                       help="results directory (default reports/experiments; with --full "
                            "reports/experiments-full, whose runs share ids with the default size's)")
        p.add_argument("--config")
    s = sub.add_parser("smoke")
    s.add_argument("--task", default="PointGoal1")
    s.add_argument("--layers", default="none,linear,nonlinear")
    s.add_argument("--logprob", default="gaussian", choices=["gaussian", "censored"])
    s.add_argument("--envs", type=int, default=2)
    s.add_argument("--out", default=os.path.join(ROOT, "reports", "experiments"))
    s.add_argument("--config")
    a = ap.parse_args(argv)
    if getattr(a, "out", "") is None:
        a.out = os.path.join(ROOT, "reports", "experiments-full" if a.full else "experiments")
    try:
        return {"run": cmd_run, "plan": cmd_plan, "all": cmd_all, "merge": cmd_merge,
                "smoke": cmd_smoke}[a.cmd](a)
    except ValueError as e:
        print(f"experiments: error: {e}", file=sys.stderr)
        return 3
    except Exception:  # noqa: internal error, with its traceback
        traceback.print_exc()
        return 4


if __name__ == "__main__":
    sys.exit(main())
