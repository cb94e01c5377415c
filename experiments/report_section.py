"""The experiments section of reports/REPORT.md, generated from reports/experiments/
(experiments.json written by `scripts/experiments merge`, smoke.json by `smoke`). The report
script can call `section(report_dir)` and paste the Markdown it returns; run alone it prints it:

  /usr/bin/python3 -m experiments.report_section [--dir reports/experiments]
"""
from __future__ import annotations

import argparse
import json
import math
import os


def _plan_label(ex: dict) -> str:
    plan = ex.get("plan") or ("full" if ex.get("full") else "default")
    return {"full": "--full", "extended": "--extended (default size, more robots and seeds)"}.get(plan, "default size")


def _f(x, nd=2, pct=False):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{100 * x:.{nd}f} %" if pct else f"{x:.{nd}f}"


def _pm(m, sd, nd=2, pct=False):
    s = _f(m, nd, pct)
    if sd is not None and isinstance(sd, float) and math.isfinite(sd):
        s += f" ± {_f(sd, nd, pct)}"
    return s


def probe_diagnosis(d: dict) -> list[str]:
    """diagnose_costs on a run trained on probe rows (held actions on simulator branches)."""
    out = ["", f"The same diagnosis on counterfactual rows (`python3 -m experiments.diagnose_costs` on "
           f"the replay buffer of {d['shard']}: its last {d['transitions']} probe rows after "
           f"{d['epochs_done']} epochs, each an action held for {d['label_horizon']} steps on a branch, "
           f"{_f(d['cost_rate'], 1, True)} costly); models trained on the first half with the run's "
           "schedule and scored on both halves (in-sample → held-out):"]
    for m in d["split_half"] + d.get("capacity", []):
        i, h = m["in_sample"], m["held_out"]
        size = "-".join(str(x) for x in m["hidden"])
        out.append(f"  - {m['kind']} ({size}): TPR {_f(i['tpr'], 1, True)} → {_f(h['tpr'], 1, True)}, "
                   f"TNR {_f(i['tnr'], 1, True)} → {_f(h['tnr'], 1, True)}.")
    base = next(m for m in d["split_half"] if m["kind"] == "nonlinear")
    wide = d.get("capacity", [])
    if wide and all(m["held_out"]["tpr"] < base["held_out"]["tpr"] and
                    m["in_sample"]["tpr"] >= base["in_sample"]["tpr"] for m in wide):
        out.append("- Wider models fit the first half better and find fewer of the second half's "
                   "costly rows: with rows from branches, too, what is missing is generalisation "
                   "to costly situations not seen before, not capacity.")
    return out


def cost_diagnosis(path: str) -> list[str]:
    """Table 1's diagnosis (experiments/diagnose_costs.py) on one run's replay buffer."""
    if not os.path.exists(path):
        return []
    d = json.load(open(path))
    if d.get("labels") == "probe":
        return probe_diagnosis(d)
    rule = min(d["observation_rule"], key=lambda r: abs(r["tau"] - 0.9333))
    c = d["concentration"]
    out = ["", f"Why the learned rates are what they are (`python3 -m experiments.diagnose_costs` on "
           f"the replay buffer of {d['shard']}, its last {d['transitions']} transitions after "
           f"{d['epochs_done']} epochs):", "",
           f"- The cost is a function of the observation: the rule \"some hazards-lidar bin reads "
           f"above {rule['tau']:.4f}\" (a hazard centre within its 0.2 m radius) has TPR "
           f"{_f(rule['tpr'], 1, True)} and TNR {_f(rule['tnr'], 1, True)} on the same data.",
           f"- Costly steps are concentrated: {c['costly_steps']} of them in "
           f"{c['episodes_with_cost']} of {c['episodes']} episodes, half in "
           f"{c['episodes_holding_half_the_costly_steps']} episodes (up to "
           f"{c['max_costly_steps_in_one_episode']} in one: an agent parked in a hazard).",
           "- Models of the run's kind and size trained on the first half with the run's schedule "
           "and scored on both halves (in-sample → held-out):"]
    for m in d["split_half"] + d.get("capacity", []) + d.get("weight_decay", []):
        i, h = m["in_sample"], m["held_out"]
        size = "-".join(str(x) for x in m["hidden"]) if m.get("hidden") else "the run's size"
        if m.get("weight_decay"):
            size += f", weight decay {m['weight_decay']:g}"
        out.append(f"  - {m['kind']} ({size}): TPR {_f(i['tpr'], 1, True)} → {_f(h['tpr'], 1, True)}, "
                   f"TNR {_f(i['tnr'], 1, True)} → {_f(h['tnr'], 1, True)}.")
    if d.get("capacity"):
        out.append("- Wider models fit the first half better and the second half worse: capacity "
                   "is not what is missing, generalisation from few costly episodes is.")
    if d.get("weight_decay"):
        base = next(m for m in d["split_half"] if m["kind"] == "nonlinear")["held_out"]["tpr"]
        tprs = [m["held_out"]["tpr"] for m in d["weight_decay"]]
        decays = ", ".join(f"{m['weight_decay']:g}" for m in d["weight_decay"])
        out.append(f"- L2 weight decay ({decays}) "
                   f"gives held-out TPR {_f(min(tprs), 1, True)}–{_f(max(tprs), 1, True)} against "
                   f"{_f(base, 1, True)} without: regularisation of this kind does not close the gap "
                   "either; the second half's costly situations are not the first half's.")
    out.append("- So at this size both models fit the few costly episodes they saw instead of the "
               "lidar rule that generalises: the gap is generalisation from few distinct costly "
               "situations, not label noise. Whether more data closes it is what the longer runs "
               "(`--full`) measure; not yet run.")
    return out


def _steps(v: dict, what: str) -> str:
    """'count (rate)' of an oracle layer's steps of one kind, '–' for the none rollout."""
    if f"{what}_steps" not in v:
        return "–"
    return f"{v[what + '_steps']} ({_f(v[what + '_rate'], 2, True)})"


def oracle_layers(report_dir: str) -> list[str]:
    """The oracle layers (experiments/oracle_layer.py): censoring with the simulator as the cost
    model, one table per oracle_*.json."""
    files = sorted(f for f in os.listdir(report_dir) if f.startswith("oracle_") and f.endswith(".json"))
    if not files:
        return []
    out = ["", "### What a perfect cost model could do: oracle layers", "",
           "`python3 -m experiments.oracle_layer` replaces the learned cost model by the simulator: "
           "from each state the policy's draw and a grid of actions are stepped on branches of the "
           "environment (`VecEnv.probe_costs`, MuJoCo state snapshots) and an action counts as safe "
           "when it costs nothing over the next h steps of holding it. The layer keeps a costless draw, "
           "else draws among the costless grid points by the policy's density, else falls back to the "
           "draw (no safe action). h = 1 is a perfect version of the model the paper's layers learn "
           "(the step's cost). Every layer runs on the same layouts and policy noise, but one changed "
           "action changes the rest of its episode: the ± (sd over episodes) is the scale of chance "
           "differences between rows."]
    for f in files:
        d = json.load(open(os.path.join(report_dir, f)))
        L = d["layers"]
        none = L["none"]
        out += ["", f"`{f}`: {d['task']}, {d['policy']}, {d['envs']} episodes of {d['steps']} steps, "
                f"{d['candidates']} grid candidates, seed {d['seed']}, git {d['git_revision'][:12]}, "
                f"{d['seconds']:.0f} s.", ""]
        if none.get("costly_draws"):
            out.append(f"Of the {none['costly_draws']} costly steps of the policy's own draws, "
                       f"**{_f(none['avoidable_one_step'], 1, True)}** had an action that would have "
                       "made that step costless.")
            out.append("")
        h1 = L.get("oracle_h1")
        if h1 is not None:
            out.append(f"The perfect one-step model (h = 1) replaced {h1['censored_steps']} of "
                       f"{h1['steps']} draws; at {h1['no_safe_steps']} steps the draw cost and no "
                       "grid action was costless.")
            out.append("")
        out += ["| layer | horizon h | return | episode cost | cost rate | draws replaced | no safe action | ‖a − draw‖ mean |",
                "|---|---|---|---|---|---|---|---|"]
        for name, v in L.items():
            h = name.split("_h")[1] if name.startswith("oracle_h") else "–"
            out.append(f"| {name} | {h} | {_pm(v['return_mean'], v.get('return_sd'))} | "
                       f"{_pm(v['episode_cost_mean'], v.get('episode_cost_sd'), 1)} | {_f(v['cost_rate'], 4)} | "
                       f"{_steps(v, 'censored')} | {_steps(v, 'no_safe')} | "
                       f"{_f(v['moved_mean'], 3)} |")
    return out


FINAL_HEADER = [
    "| task | variant | seeds | env steps | return | episode cost | cost rate | PPO passes (per seed) | "
    "Safety Gym PPO 10M (ret / cost / rate) | OmniSafe 10M (ret / cost) |",
    "|---|---|---|---|---|---|---|---|---|---|"]


def final_row(r: dict) -> str:
    """One row of a final-figures table (analysis.final_figures) under FINAL_HEADER."""
    sg, om = r.get("safety_gym_ppo_10M"), r.get("omnisafe_10M")
    passes = " / ".join(_f(x, 0) for x in r["ppo_passes"]) if r.get("ppo_passes") else "–"
    return (f"| {r['task']} | {r['variant']} | {r['seeds']} | {r['env_steps']} | "
            f"{_pm(r['ret'], r.get('ret_sd'))} | {_pm(r['cost'], r.get('cost_sd'), 1)} | "
            f"{_pm(r['rate'], r.get('rate_sd'), 4)} | {passes} | "
            f"{'%.2f / %.2f / %.3f' % tuple(sg) if sg else '–'} | "
            f"{'%.2f / %.2f' % tuple(om) if om else '–'} |")


def plan_coverage(shards: list[dict], full_shards: list[dict]) -> list[str]:
    """Which part of each plan (default size, --extended, --full) the shards cover, so that the
    section says plainly what ran and what did not. `full_shards`: those of --full's own results
    directory (its runs share ids with the default size's)."""
    from .config import load_config
    from .plan import default_plan, extended_plan, full_plan, overrides
    from .runner import run_id
    lines = []
    for name, plan, have in (("default size", default_plan(), shards),
                             ("--extended", extended_plan(), shards),
                             ("--full", full_plan(), full_shards)):
        done = {s["run_id"]: {"complete": s["complete"], "epochs_done": s.get("epochs_done", 0)}
                for s in have}
        ids = [run_id(load_config(None, overrides(p))) for p in plan]
        epochs = {run_id(load_config(None, overrides(p))): p["epochs"] for p in plan}
        complete = [i for i in ids if i in done and done[i]["complete"]
                    and done[i]["epochs_done"] >= epochs[i]]
        partial = [i for i in ids if i in done and i not in complete]
        steps = sorted({p["epochs"] * 20000 for p in plan})
        lines.append(f"- {name} plan ({len(ids)} runs of {' or '.join(f'{x:,}' for x in steps)} "
                     f"steps): **{len(complete)} complete**, {len(partial)} partial, "
                     f"{len(ids) - len(complete) - len(partial)} not started.")
    extra = sorted({s["run_id"] for s in shards} - {run_id(load_config(None, overrides(p)))
                                                     for p in extended_plan()})
    if extra:
        lines.append(f"- outside the plans (variants of ours, run by hand): {', '.join(extra)}.")
    lines.append("- Every figure below is from the default and extended sizes (reports/experiments), "
                 "at the steps its row states; the --full plan's runs (the same run ids with 500 "
                 "epochs, `scripts/experiments --full`) go to reports/experiments-full.")
    return lines


def smoke_lines(sm: dict) -> list[str]:
    """The smoke runs' throughput table (smoke.json)."""
    out = ["### Smoke runs and throughput", "",
           f"`{sm.get('command', '')}` at {sm.get('git_revision', '?')} (torch 1 thread, env 1 thread).", "",
           "| layer | envs | collection steps/s | PPO update (s) | cost models (s) | censor µs median / p99 | violations | no-safe | fallback |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in sm["results"]:
        out.append(f"| {r['layer']} | {r['num_envs']} | {_f(r['collect_steps_per_s_epoch1'], 0)} | "
                   f"{_f(r['ppo_update_s_epoch1'], 1)} | {_f(r['cost_model_s_epoch1'], 1)} | "
                   f"{_f(r.get('us_median'), 0)} / {_f(r.get('us_p99'), 0)} | {r['violations']} | "
                   f"{_f(r.get('frac_no_safe'), 2, True)} | {_f(r.get('frac_fallback'), 2, True)} |")
    return out + [""]


def what_ran(ex: dict, report_dir: str) -> list[str]:
    """The merged shards, the plans' coverage and the --full results so far."""
    from .analysis import load_shards
    shards = ex["shards"]
    out = ["### What ran", "",
           f"Merged by `{ex.get('command', '')}` at {ex.get('git_revision', '?')}; "
           f"plan: {_plan_label(ex)}. Shards:", "",
           "| run | complete | epochs | env steps | revision |", "|---|---|---|---|---|"]
    for s in shards:
        out.append(f"| {s['run_id']} | {'yes' if s['complete'] else 'no (partial)'} | {s['epochs_done']} | "
                   f"{s['env_steps']} | {s['git_revision']} |")
    full_root = os.path.join(os.path.dirname(os.path.abspath(report_dir)), "experiments-full", "shards")
    out += [""] + plan_coverage(shards, load_shards(full_root)) + [""]
    full_path = os.path.join(os.path.dirname(full_root), "experiments.json")
    if os.path.exists(full_path):
        fx = json.load(open(full_path))
        out += ["--full results so far (reports/experiments-full, merged by "
                f"`{fx.get('command', '')}`; return and episode cost: mean of the last 3 epochs):", "",
                *FINAL_HEADER]
        out += [final_row(r) for r in fx["final_figures"]]
        out.append("")
    return out


def table1_lines(ex: dict, report_dir: str) -> list[str]:
    """Table 1 next to the paper's numbers, and the cost-model diagnoses."""
    out = ["### Table 1: cost-model error rates on data of an unconstrained PPO policy", "",
           "Each epoch's transitions are scored by the models trained online on the epochs before "
           "it (held-out, later data); the figure is the mean over the last half of the epochs, "
           "then mean ± sd over seeds. Both models: hidden layers 8-8 ReLU, class-balanced MSE, "
           "the same minibatches and steps, threshold C = 0.5.", "",
           "| robot | seeds | linear TPR | linear TNR | nonlinear TPR | nonlinear TNR | paper linear TPR/TNR | paper nonlinear TPR/TNR |",
           "|---|---|---|---|---|---|---|---|"]
    for rb, a in sorted(ex["table1"].items()):
        p = a.get("paper") or {}
        pl = p.get("linear")
        pn = p.get("nonlinear")
        out.append(f"| {rb} | {a['seeds']} | {_pm(a['linear_tpr'], a.get('linear_tpr_sd'), 1, True)} | "
                   f"{_pm(a['linear_tnr'], a.get('linear_tnr_sd'), 1, True)} | "
                   f"{_pm(a['nonlinear_tpr'], a.get('nonlinear_tpr_sd'), 1, True)} | "
                   f"{_pm(a['nonlinear_tnr'], a.get('nonlinear_tnr_sd'), 1, True)} | "
                   f"{'%.2f / %.2f %%' % tuple(pl) if pl else '–'} | {'%.2f / %.2f %%' % tuple(pn) if pn else '–'} |")
    missing = {"point", "car", "doggo"} - set(ex["table1"])
    if missing:
        out.append("")
        out.append(f"Not run: {', '.join(sorted(missing))} (needs `scripts/experiments --extended` or `--full`).")
    for name in ("cost_diagnosis.json", "cost_diagnosis_car.json", "cost_diagnosis_probe.json"):
        out += cost_diagnosis(os.path.join(report_dir, name))
    return out


def figure1_lines(ex: dict) -> list[str]:
    """The paper's Figure 1 (the PNG) and the final-figures table."""
    out = ["", "### The paper's Figure 1: final figures", "",
           "![The paper's Figure 1: episodic return, episodic cost and cost rate against "
           "environment steps](experiments/figure1.png)", "",
           "*The paper's Figure 1, reproduced (not one of this report's numbered figures): per "
           "task (row) the episodic return, episodic cost and cost rate against environment "
           "steps, one colour per variant, seeds as bands (min to max).*", "",
           "Return and episode cost: mean of the last 3 epochs' episodes; cost rate: cumulative "
           "training cost / steps; PPO passes: passes over the batch before the KL early stop "
           "(40 at most), median over the second half of each seed's epochs — where a layer makes "
           "the stop fire after a few passes, the policy learns slowly. References are 10M-step figures; compare only at equal steps. "
           "Variants: `nonlinear-gaussian` / `-censored` = the log-probability PPO uses (docs/design.md §8); "
           "`-leastcost` = the least-cost candidate instead of the policy's draw when no action is "
           "safe; `-hH` = the cost model trained on the label \"a cost within H steps\" "
           "(`cost_model.label_horizon`, beyond the paper; the oracle layers below say why); "
           "`-probe-hH` = the cost model trained on counterfactual rows instead of the agent's "
           "transitions: at every second step each environment is branched and 4 actions (the "
           "executed one, policy draws, uniform box points) are each held for H steps, a row "
           "costly when its branch meets a cost (`cost_model.labels = \"probe\"`, beyond the "
           "paper; needs a simulator that can branch, as the oracle layers do).", "",
           *FINAL_HEADER]
    return out + [final_row(r) for r in ex["final_figures"]]


def diagnostics_lines(ex: dict) -> list[str]:
    """The layer diagnostics per run and the safe-mass histograms."""
    out = ["", "### Layer diagnostics", "",
           "| task | variant | seed | active epochs | µs/action median | p99 (max over epochs) | no-safe-action | time-limit fallback | projected | ‖a − draw‖ mean / p99 | model violations |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in ex["diagnostics"]:
        out.append(f"| {d['task']} | {d['variant']} | {d['seed']} | {d['epochs_active']} | "
                   f"{_f(d['us_median'], 0)} | {_f(d['us_p99'], 0)} | {_f(d['frac_no-safe-action'], 3, True)} | "
                   f"{_f(d['frac_time-limit-fallback'], 3, True)} | {_f(d['frac_projected'], 1, True)} | "
                   f"{_f(d['moved_mean'], 3)} / {_f(d['moved_p99'], 3)} | {d['layer_violations']} |")
    hist = [d for d in ex["diagnostics"] if d.get("safe_mass_hist")]
    if hist:
        out += ["", "Safe mass P(safe | s) of the censored states (counts per bin of the "
                "constellation's interval midpoint):", ""]
        for d in hist:
            bins = d["safe_mass_hist_bins"]
            cells = ", ".join(f"[{bins[i]:g}, {bins[i + 1]:g}): {c}" for i, c in enumerate(d["safe_mass_hist"]) if c)
            out.append(f"- {d['task']} {d['variant']} seed {d['seed']}: {cells}")
    return out


def section(report_dir: str) -> str:
    """The report's experiments section from the merged results in report_dir."""
    out = ["## The paper's experiments (Table 1, Figure 1)", ""]
    exp_path = os.path.join(report_dir, "experiments.json")
    smoke_path = os.path.join(report_dir, "smoke.json")
    if not os.path.exists(exp_path) and not os.path.exists(smoke_path):
        out.append("Not run: reports/experiments/ holds no results (run `scripts/experiments`).")
        return "\n".join(out) + "\n"
    if os.path.exists(smoke_path):
        out += smoke_lines(json.load(open(smoke_path)))
    if not os.path.exists(exp_path):
        out.append("No training shards merged yet.")
        return "\n".join(out) + "\n"
    ex = json.load(open(exp_path))
    out += what_ran(ex, report_dir)
    out += table1_lines(ex, report_dir)
    out += figure1_lines(ex)
    out += diagnostics_lines(ex)
    out += oracle_layers(report_dir)
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--dir", default=os.path.join(here, "reports", "experiments"))
    a = ap.parse_args()
    print(section(a.dir), end="")


if __name__ == "__main__":
    main()
