"""The experiments command line: exit codes and messages for bad input."""
import json
import os
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.run([sys.executable, "-m", "experiments.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, **kw)


def test_bad_config_file_exits_3_naming_it(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[ppo]\nclip = -1.0\n")
    r = cli("run", "--shard-dir", str(tmp_path / "s"), "--config", str(p))
    assert r.returncode == 3 and "ppo.clip" in r.stderr and str(p) in r.stderr


def test_bad_command_line_exits_2():
    assert cli("run", "--layer", "quadratic", "--shard-dir", "x").returncode == 2
    assert cli("all", "--shard", "3/2").returncode == 3


def test_plan_lists_the_default_size():
    r = cli("plan")
    assert r.returncode == 0
    plan = json.loads(r.stdout)
    variants = {(p["task"], p["layer"], p["algo"], p["logprob"], p["epochs"]) for p in plan}
    assert variants == {("PointGoal1", "none", "ppo", "gaussian", 25),
                        ("PointGoal1", "linear", "ppo", "gaussian", 25),
                        ("PointGoal1", "nonlinear", "ppo", "gaussian", 25),
                        ("PointGoal1", "nonlinear", "ppo", "censored", 25),
                        ("PointGoal1", "none", "ppo_lag", "gaussian", 25)}


def test_unknown_task_exits_3_listing_names(cx, tmp_path):
    r = cli("run", "--task", "PointGoal9", "--shard-dir", str(tmp_path / "s"))
    assert r.returncode == 3 and "PointGoal1" in r.stderr, r.stderr


def test_extended_plan_adds_table1_robots_and_seeds_after_the_default():
    default = json.loads(cli("plan").stdout)
    r = cli("plan", "--extended")
    assert r.returncode == 0
    ext = json.loads(r.stdout)
    assert ext[:len(default)] == default
    added = ext[len(default):]
    assert added[0]["layer"] == "nonlinear" and added[0]["no_safe"] == "least_cost"
    assert [(p["task"], p["layer"], p["seed"]) for p in added[1:3]] == [("CarGoal1", "none", 0),
                                                                       ("DoggoGoal1", "none", 0)]
    point = {(p["layer"], p["algo"], p["logprob"], p["seed"]) for p in added[1:] if p["task"] == "PointGoal1"}
    assert {s for *_, s in point} == {1, 2} and len(point) == 10
    assert all(p["epochs"] == 25 for p in ext)
    assert cli("plan", "--extended", "--full").returncode == 3


def test_all_refuses_a_finished_shard_of_another_configuration(tmp_path):
    # a finished 1-epoch run where a plan of 2-epoch runs has the same run id (as a 500 000-step
    # shard would be for --full's 10M-step run): skipping it would pass it off as the longer run
    sys.path.insert(0, ROOT)
    from experiments.config import load_config
    from experiments.plan import default_plan, overrides
    from experiments.runner import run_id
    spec = default_plan(1)[0]
    cfg = load_config(None, overrides(spec))
    d = tmp_path / "shards" / run_id(cfg)
    d.mkdir(parents=True)
    (d / "result.json").write_text(json.dumps({"config": cfg, "complete": True}))
    r = cli("all", "--epochs", "2", "--out", str(tmp_path))
    assert r.returncode == 3, r.stderr
    assert "another configuration" in r.stderr and "run.epochs" in r.stderr and str(d) in r.stderr
