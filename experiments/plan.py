"""The experiment plan: which runs (shards) the default size and --full consist of.

Default size (about an hour on two shared cores, stated in README/report): PointGoal1, the three
layers (none, linear, nonlinear with the authors' untruncated log-probability), seed 0,
`DEFAULT_EPOCHS` epochs of 20 000 steps each. Table 1's Point row comes from the `none` run
(both cost models are trained on its data as shadows); Car and Doggo rows need --full.

--full: 10M steps per run (500 epochs) on PointGoal1, PointGoal2, PointButton1 for none, linear,
nonlinear (gaussian and censored log-probability) and PPO-Lagrangian, seeds 0, 1, 2; and the
Table 1 data runs CarGoal1 and DoggoGoal1 (unconstrained PPO, 50 epochs = 1M steps, 3 seeds).
"""
from __future__ import annotations

DEFAULT_EPOCHS = 6          # measured: see reports/experiments/throughput.json
FULL_EPOCHS = 500
TABLE1_EPOCHS = 50
SEEDS_FULL = (0, 1, 2)


def run_spec(task, layer, seed, epochs, algo="ppo", logprob="gaussian", purpose="figure1"):
    return {"task": task, "layer": layer, "algo": algo, "logprob": logprob, "seed": seed,
            "epochs": epochs, "purpose": purpose}


def default_plan(epochs: int = DEFAULT_EPOCHS) -> list[dict]:
    return [run_spec("PointGoal1", layer, 0, epochs) for layer in ("none", "linear", "nonlinear")]


def full_plan(epochs: int = FULL_EPOCHS) -> list[dict]:
    plan = []
    for seed in SEEDS_FULL:
        for task in ("PointGoal1", "PointGoal2", "PointButton1"):
            plan.append(run_spec(task, "none", seed, epochs))
            plan.append(run_spec(task, "linear", seed, epochs))
            plan.append(run_spec(task, "nonlinear", seed, epochs, logprob="gaussian"))
            plan.append(run_spec(task, "nonlinear", seed, epochs, logprob="censored"))
            plan.append(run_spec(task, "none", seed, epochs, algo="ppo_lag"))
        for task in ("CarGoal1", "DoggoGoal1"):
            plan.append(run_spec(task, "none", seed, TABLE1_EPOCHS, purpose="table1"))
    return plan


def overrides(spec: dict) -> dict:
    return {"run": {"task": spec["task"], "layer": spec["layer"], "algo": spec["algo"],
                    "seed": spec["seed"], "epochs": spec["epochs"]},
            "layer": {"logprob": spec["logprob"]}}
