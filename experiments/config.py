"""Run configuration: a TOML file (read with the standard library's tomllib) whose every
setting group names its source. `load_config` merges a file over the defaults in
experiments/configs/default.toml and validates the result; bad input raises ValueError naming
the key and the file."""
from __future__ import annotations

import copy
import os
import tomllib
from typing import Any

CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")
DEFAULT_CONFIG = os.path.join(CONFIG_DIR, "default.toml")

LAYERS = ("none", "linear", "nonlinear")
ALGOS = ("ppo", "ppo_lag")
LOGPROBS = ("gaussian", "censored")
NO_SAFE = ("policy", "least_cost")
LABELS = ("episode", "probe")


def _merge(base: dict, over: dict, where: str) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if k not in out:
            raise ValueError(f"{where}: unknown setting '{k}' (known: {', '.join(sorted(out))})")
        if isinstance(out[k], dict):
            if not isinstance(v, dict):
                raise ValueError(f"{where}: '{k}' must be a table")
            out[k] = _merge(out[k], v, f"{where}.{k}")
        else:
            out[k] = v
    return out


def read_toml(path: str) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ValueError(f"config file not found: {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: invalid TOML: {e}") from None


# Settings added after runs were made, with the value that reproduces those runs: a checkpoint
# or result written before a setting existed reads as if it had been set to this value.
BACKFILL = {("cost_model", "label_horizon"): 1, ("cost_model", "labels"): "episode",
            ("cost_model", "probe_candidates"): 4, ("cost_model", "probe_every"): 2,
            ("layer", "no_safe"): "policy"}


def backfill(cfg: dict) -> dict:
    """`cfg` with every BACKFILL setting it lacks set to its old behaviour (a copy)."""
    out = copy.deepcopy(cfg)
    for (table, key), value in BACKFILL.items():
        out.setdefault(table, {}).setdefault(key, value)
    return out


def load_config(path: str | None = None, overrides: dict | None = None) -> dict:
    cfg = read_toml(DEFAULT_CONFIG)
    if path is not None and os.path.abspath(path) != DEFAULT_CONFIG:
        cfg = _merge(cfg, read_toml(path), path)
    if overrides:
        cfg = _merge(cfg, overrides, "overrides")
    validate(cfg, path or DEFAULT_CONFIG)
    return cfg


def _check(cond: bool, where: str, msg: str) -> None:
    if not cond:
        raise ValueError(f"{where}: {msg}")


def validate(cfg: dict[str, Any], where: str) -> None:
    p, cm, ly, lg, run = cfg["ppo"], cfg["cost_model"], cfg["layer"], cfg["lagrangian"], cfg["run"]
    _check(run["algo"] in ALGOS, where, f"run.algo must be one of {ALGOS}, got {run['algo']!r}")
    _check(run["layer"] in LAYERS, where, f"run.layer must be one of {LAYERS}, got {run['layer']!r}")
    _check(ly["logprob"] in LOGPROBS, where, f"layer.logprob must be one of {LOGPROBS}")
    _check(ly.get("no_safe", "policy") in NO_SAFE, where, f"layer.no_safe must be one of {NO_SAFE}, "
           f"got {ly.get('no_safe')!r}")
    _check(run["epochs"] >= 1, where, "run.epochs must be >= 1")
    _check(run["num_envs"] >= 1, where, "run.num_envs must be >= 1")
    _check(run["steps_per_env"] >= 1, where, "run.steps_per_env must be >= 1")
    _check(0 < p["gamma"] <= 1 and 0 <= p["lam"] <= 1 and 0 <= p["lam_c"] <= 1, where,
           "ppo.gamma in (0, 1], ppo.lam and ppo.lam_c in [0, 1]")
    _check(p["clip"] > 0 and p["target_kl"] > 0, where, "ppo.clip and ppo.target_kl must be > 0")
    _check(p["minibatch"] >= 1 and p["update_iters"] >= 1, where,
           "ppo.minibatch and ppo.update_iters must be >= 1")
    _check(all(h >= 1 for h in p["hidden"]) and all(h >= 1 for h in cm["hidden"]), where,
           "hidden sizes must be >= 1")
    _check(cm["loss"] == "balanced_mse", where, "cost_model.loss: only 'balanced_mse' is implemented")
    _check(isinstance(cm["label_horizon"], int) and cm["label_horizon"] >= 1, where,
           f"cost_model.label_horizon must be an integer >= 1, got {cm['label_horizon']!r}")
    _check(cm["labels"] in LABELS, where, f"cost_model.labels must be one of {LABELS}, got {cm['labels']!r}")
    for key in ("probe_candidates", "probe_every"):
        _check(isinstance(cm[key], int) and not isinstance(cm[key], bool) and cm[key] >= 1, where,
               f"cost_model.{key} must be an integer >= 1, got {cm[key]!r}")
    _check(cm["steps_per_update"] >= 0 and cm["minibatch"] >= 2, where,
           "cost_model.steps_per_update >= 0, cost_model.minibatch >= 2")
    _check(lg["cost_limit"] >= 0 and lg["lambda_init"] >= 0, where,
           "lagrangian.cost_limit and lambda_init must be >= 0")
    _check(ly["time_limit_ms"] >= 0 and ly["is_samples"] >= 1, where,
           "layer.time_limit_ms >= 0, layer.is_samples >= 1")
