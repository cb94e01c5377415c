"""The experiment plan: which runs (shards) the default size and --full consist of.

Default size (about 80 CPU minutes per 3 runs: 40-50 min for the first three on two idle cores,
then the last two): PointGoal1, seed 0, `DEFAULT_EPOCHS` (25) epochs of 20 000 steps each
(500 000 steps per run), 3 runs at once: the three layers of Figure 1 (none, linear, nonlinear
with the authors' untruncated log-probability), then the nonlinear layer with the censored
log-probability and PPO-Lagrangian. Table 1's Point row comes from the `none` run (both cost
models are trained on its data as shadows); Car and Doggo rows need --full.

--extended: the default size carried further at the same 25 epochs per run, in the order that adds
most per CPU hour: the nonlinear layer with the least-cost no-safe-action fallback (a variant of
ours: where the root is proven dead the candidate of least predicted cost is executed instead of
the policy's draw), Table 1's Car and Doggo rows (unconstrained PPO on CarGoal1, DoggoGoal1, seed
0), none and nonlinear on PointGoal1 seed 1 and on PointButton1 and PointGoal2 seed 0 (the
paper's claim on Figure 1's three tasks), then the other variants of the two other tasks and of
seeds 1 and 2, then the Car and Doggo data runs of seeds 1 and 2. The default plan's five runs are its first part (they are
skipped when finished), so `--extended` only adds shards.

--full: 10M steps per run (500 epochs) on PointGoal1, PointGoal2, PointButton1 for none, linear,
nonlinear (gaussian and censored log-probability) and PPO-Lagrangian, seeds 0, 1, 2; and the
Table 1 data runs CarGoal1 and DoggoGoal1 (unconstrained PPO, 50 epochs = 1M steps, 3 seeds).
"""
from __future__ import annotations

# Sizing (measured, reports/experiments/measurements/): one 20 000-step PointGoal1 epoch costs
# 62 CPU seconds (32 PPO iterations; 40 at most: ~75 s), collection and cost models included.
# Three runs sharing two cores: 3 x 25 x 62-75 s / 2 = 39-47 min; the last two runs ~26-31 min more.
# 25 epochs = 500 000 steps/run.
DEFAULT_EPOCHS = 25
DEFAULT_JOBS = 3
FULL_EPOCHS = 500
TABLE1_EPOCHS = 50
SEEDS_FULL = (0, 1, 2)
TABLE1_TASKS = ("CarGoal1", "DoggoGoal1")  # Table 1's other robots (data runs, no layer)


def run_spec(task, layer, seed, epochs, algo="ppo", logprob="gaussian", purpose="figure1",
             no_safe="policy", label_horizon=1, labels="episode"):
    spec = {"task": task, "layer": layer, "algo": algo, "logprob": logprob, "seed": seed,
            "epochs": epochs, "purpose": purpose}
    if no_safe != "policy":
        spec["no_safe"] = no_safe
    if label_horizon != 1:
        spec["label_horizon"] = label_horizon
    if labels != "episode":
        spec["labels"] = labels
    return spec


def default_plan(epochs: int = DEFAULT_EPOCHS) -> list[dict]:
    """Figure 1's three layers first (the paper's), then the nonlinear layer with the censored
    log-probability (the term the authors blame for their collapses) and PPO-Lagrangian (the
    standard safe-RL baseline the paper does not have)."""
    plan = [run_spec("PointGoal1", layer, 0, epochs) for layer in ("none", "linear", "nonlinear")]
    plan.append(run_spec("PointGoal1", "nonlinear", 0, epochs, logprob="censored"))
    plan.append(run_spec("PointGoal1", "none", 0, epochs, algo="ppo_lag"))
    return plan


def extended_plan(epochs: int = DEFAULT_EPOCHS) -> list[dict]:
    plan = default_plan(epochs)
    plan.append(run_spec("PointGoal1", "nonlinear", 0, epochs, no_safe="least_cost"))
    plan += [run_spec(task, "none", 0, epochs, purpose="table1") for task in TABLE1_TASKS]
    # the two layers the paper's claim is about: a second seed on PointGoal1, then Figure 1's
    # other tasks; then the rest of the seeds and variants
    pairs = [("PointGoal1", 1), ("PointButton1", 0), ("PointGoal2", 0)]
    plan += [run_spec(task, layer, seed, epochs) for task, seed in pairs for layer in ("none", "nonlinear")]
    # Figure 1's other two tasks get their remaining layers (linear, censored, PPO-Lagrangian)
    # before PointGoal1 gets more seeds: a band needs a curve first
    rest = [dict(p, task=task) for task in ("PointButton1", "PointGoal2") for p in default_plan(epochs)]
    rest += [dict(p, seed=seed) for seed in (1, 2) for p in default_plan(epochs)]
    head = {_key(p) for p in plan}
    plan += [p for p in rest if _key(p) not in head]
    for seed in (1, 2):
        plan += [run_spec(task, "none", seed, epochs, purpose="table1") for task in TABLE1_TASKS]
    return plan


def _key(p: dict) -> tuple:
    return (p["task"], p["layer"], p["algo"], p["logprob"], p["seed"], p.get("no_safe", "policy"),
            p.get("label_horizon", 1), p.get("labels", "episode"))


def full_plan(epochs: int = FULL_EPOCHS) -> list[dict]:
    plan = []
    for seed in SEEDS_FULL:
        for task in ("PointGoal1", "PointGoal2", "PointButton1"):
            plan.append(run_spec(task, "none", seed, epochs))
            plan.append(run_spec(task, "linear", seed, epochs))
            plan.append(run_spec(task, "nonlinear", seed, epochs, logprob="gaussian"))
            plan.append(run_spec(task, "nonlinear", seed, epochs, logprob="censored"))
            plan.append(run_spec(task, "none", seed, epochs, algo="ppo_lag"))
        for task in TABLE1_TASKS:
            plan.append(run_spec(task, "none", seed, TABLE1_EPOCHS, purpose="table1"))
    return plan


def overrides(spec: dict) -> dict:
    return {"run": {"task": spec["task"], "layer": spec["layer"], "algo": spec["algo"],
                    "seed": spec["seed"], "epochs": spec["epochs"]},
            "layer": {"logprob": spec["logprob"], "no_safe": spec.get("no_safe", "policy")},
            "cost_model": {"label_horizon": spec.get("label_horizon", 1),
                           "labels": spec.get("labels", "episode")}}
