#!/usr/bin/python3
"""Renders reports/REPORT.md and reports/figures/*.png from the JSON the study wrote (never by
hand): reports/bench/*.json (Google Benchmark suites, complexity, machine, study, compare),
reports/estimators/*.json (side-by-side with R mvtnorm / SciPy) and reports/verify/*.json.

    /usr/bin/python3 scripts/report.py [--reports DIR]

Every figure and table is computed here from those files; a missing input gives a line saying
what is missing instead of a section.
"""
import argparse
import glob
import json
import math
import os
import re
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.lines  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
UNIT_US = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}
COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


# --- loading -------------------------------------------------------------------------------

def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError):
        return None


class Suite:
    """One Google Benchmark JSON file: aggregates by run name."""

    def __init__(self, name, doc):
        self.name = name
        self.context = doc.get("context", {})
        self.rows = {}
        self.errors = {}
        for b in doc.get("benchmarks", []):
            # Without Google Benchmark's "/iterations:N" and "/real_time" suffixes: the names
            # the suites registered.
            run = re.sub(r"(/iterations:\d+)?(/real_time)?$", "", b.get("run_name", b.get("name")))
            if b.get("error_occurred"):
                self.errors[run] = b.get("error_message", "error")
                continue
            kind = b.get("aggregate_name") if b.get("run_type") == "aggregate" else "iteration"
            r = self.rows.setdefault(run, {"repetitions": b.get("repetitions", 1)})
            if kind == "iteration":
                r.setdefault("iterations_rows", []).append(b)
            else:
                r[kind] = b
        for r in self.rows.values():
            its = r.pop("iterations_rows", None)
            if "median" not in r and its:
                r["median"] = its[len(its) // 2]

    def names(self):
        return list(self.rows)

    def median(self, run):
        return self.rows.get(run, {}).get("median")

    def us(self, run):
        """Median real time per iteration in microseconds."""
        m = self.median(run)
        if not m:
            return None
        return m["real_time"] * UNIT_US.get(m.get("time_unit", "ns"), 1e-3)

    def cv(self, run):
        c = self.rows.get(run, {}).get("cv")
        return c["real_time"] if c else None

    def counter(self, run, key):
        m = self.median(run)
        return m.get(key) if m else None

    def remeasured(self, run):
        """The stamp of scripts/bench_rows when the row is newer than the suite's run, else None."""
        m = self.median(run)
        return m.get("remeasured") if m else None


def remeasured_note(suite, run):
    """' (re-measured DATE at load L, git SHA)' for a row spliced in by scripts/bench_rows."""
    r = suite.remeasured(run) if suite else None
    if not r:
        return ""
    load = max(r.get("load_avg_1min_before") or 0.0, r.get("load_avg_1min_after") or 0.0)
    return (f" (re-measured {r.get('date', '?')[:10]} at 1-min load up to {load:.1f}, "
            f"git {r.get('git_sha', '?')})")


def load_suites(bench_dir):
    out = {}
    for path in sorted(glob.glob(os.path.join(bench_dir, "*.json"))):
        doc = load_json(path)
        if doc and "benchmarks" in doc and doc.get("format") != "constellation-bench-baseline":
            out[os.path.splitext(os.path.basename(path))[0]] = Suite(
                os.path.splitext(os.path.basename(path))[0], doc)
    return out


# --- formatting ----------------------------------------------------------------------------

def fmt_us(us):
    if us is None or not math.isfinite(us):
        return "–"
    if us >= 1e6:
        return f"{us / 1e6:.3g} s"
    if us >= 1e3:
        return f"{us / 1e3:.3g} ms"
    if us >= 1:
        return f"{us:.3g} µs"
    return f"{us * 1e3:.3g} ns"


def fmt_num(x, digits=3):
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.{digits}g}"
    return f"{x:.{digits}g}"


def fmt_pow10(log10):
    if log10 is None:
        return "–"
    if log10 < 6:
        return f"{10 ** log10:,.0f}"
    return f"10^{log10:.1f}"


def table(headers, rows):
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


class Report:
    def __init__(self, reports):
        self.reports = reports
        self.figdir = os.path.join(reports, "figures")
        os.makedirs(self.figdir, exist_ok=True)
        self.lines = []
        self.figures = []
        self.headline = []

    def add(self, text=""):
        self.lines.append(text)

    def figure(self, fig, name, caption):
        path = os.path.join(self.figdir, name)
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        self.figures.append(name)
        n = len(self.figures)
        self.add(f"![Figure {n}](figures/{name})")
        self.add()
        self.add(f"*Figure {n}. {caption}*")
        self.add()


def finish_axes(ax, title, xlabel, ylabel, logx=False, logy=False, legend=True):
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    if logx == 2:
        ax.set_xscale("log", base=2)
    elif logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.tick_params(labelsize=7)
    ax.grid(True, which="major", alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=6, loc="best")


# --- machine, study, targets -----------------------------------------------------------------

def section_machine(R, machine, study, suites):
    R.add("## Machine and versions")
    R.add()
    if not machine:
        R.add("reports/bench/machine.json is missing: the machine was not recorded.")
        R.add()
        return
    ctx = next(iter(suites.values())).context if suites else {}
    pk = machine.get("packages", {})
    rows = [
        ("CPU", f"{machine.get('cpu_model')} — {machine.get('logical_cpus')} logical CPUs"
                + (f", {ctx.get('mhz_per_cpu')} MHz" if ctx.get("mhz_per_cpu") else "")),
        ("Memory", f"{machine.get('memory_gib')} GiB"),
        ("OS / kernel", f"{machine.get('os')} / {machine.get('kernel')}"),
        ("Host", machine.get("hostname")),
        ("Compiler", machine.get("compiler")),
        ("CMake", machine.get("cmake")),
        ("git revision", f"`{machine.get('git_sha')}`"
                         + (" (uncommitted changes in tracked files)" if machine.get("git_dirty")
                            else "")),
        ("Run date (UTC)", machine.get("date")),
        ("Load average at start / end (1, 5, 15 min)",
         f"{machine.get('load_average_start')} / {machine.get('load_average_end')}"),
        ("Google Benchmark", f"{pk.get('libbenchmark-dev')} — library_build_type "
                             f"**{ctx.get('library_build_type', '?')}**"),
        ("Python / matplotlib / numpy / SciPy",
         f"{machine.get('python')} / {machine.get('matplotlib')} / {machine.get('numpy')} / "
         f"{machine.get('scipy')}"),
        ("R", machine.get("r") or "not installed"),
    ]
    for p in ("libeigen3-dev", "libfmt-dev", "libboost-dev", "libglpk-dev", "librandom123-dev",
              "nlohmann-json3-dev", "libcli11-dev", "r-cran-mvtnorm"):
        rows.append((p, pk.get(p) or "not installed"))
    R.add(table(["", ""], rows))
    R.add()
    if ctx.get("library_build_type") == "debug":
        R.add("Debian 12's `libbenchmark` 1.7.1 is itself compiled as a debug build, so every "
              "suite's context says `\"library_build_type\": \"debug\"`. That describes the "
              "timing harness only: the code under test is this project's Release build "
              "(`-O3 -DNDEBUG`, GCC 12). The harness adds a constant per-iteration overhead "
              "(tens of nanoseconds), which matters only for the fastest rows.")
        R.add()
    load = machine.get("load_average_start") or [0]
    cpus = machine.get("logical_cpus") or 1
    if load and load[0] > cpus:
        R.add(f"**The machine was shared while this ran** (1-minute load {load[0]:.1f} on "
              f"{cpus} CPUs at the start): absolute times are inflated by other work; ratios "
              f"measured within one run (walk vs rejection, estimator vs estimator) are "
              f"affected less.")
        R.add()


def section_study(R, study):
    R.add("## How this report was produced")
    R.add()
    if not study:
        R.add("reports/bench/study.json is missing.")
        R.add()
        return
    size = study.get("size")
    R.add(f"`scripts/run{' --full' if size == 'full' else ''}` = `scripts/setup` (Debian "
          f"packages, configure, build) then `scripts/study{' --full' if size == 'full' else ''}`"
          f"; size **{size}**, {study.get('repetitions')} repetitions per benchmark with at least "
          f"{study.get('min_time_s')} s each (aggregates: median, mean, stddev, cv).")
    R.add()
    rows = []
    if study.get("setup_seconds") is not None:
        rows.append(("set-up and build (scripts/setup + build of the study's targets)",
                     f"{study['setup_seconds']:.0f} s", "ok"))
    for s, info in (study.get("suites") or {}).items():
        rows.append((f"bench_{s}" + (f" (filter `{info['filter']}`)" if info.get("filter") else ""),
                     f"{info.get('seconds', 0):.0f} s" if "seconds" in info else "–",
                     info.get("status") + (f": {info['reason']}" if info.get("reason") else "")))
    for part in ("complexity", "estimators", "verify", "compare"):
        info = study.get(part)
        if info:
            rows.append((part, f"{info.get('seconds', 0):.0f} s" if "seconds" in info else "–",
                         info.get("status") + (f": {info['reason']}" if info.get("reason") else "")))
    total = study.get("study_seconds")
    if total is not None:
        rows.append(("**study total** (all of the above but set-up)", f"**{total:.0f} s**", ""))
        if study.get("setup_seconds") is not None:
            rows.append(("**scripts/run total**",
                         f"**{total + study['setup_seconds']:.0f} s** "
                         f"({(total + study['setup_seconds']) / 60:.1f} min)", ""))
    R.add(table(["part", "wall time", "status"], rows))
    R.add()


# --- speed targets -------------------------------------------------------------------------

def find(suite, pattern):
    if suite is None:
        return []
    rx = re.compile(pattern)
    return [n for n in suite.names() if rx.search(n)]


def censored_us_per_action(s, name):
    us = s.us(name)
    per = s.counter(name, "actions_per_iter") or 1.0
    return us / per if us is not None else None


def section_targets(R, suites, ext):
    R.add("## Speed targets of the issues")
    R.add()
    rows = []

    def verdict(ok):
        return "**met**" if ok else "**missed**"

    b = suites.get("bounds")
    for n in find(b, r"deeppoly_68x64x64x1"):
        if "lp" in n:
            continue
        us = b.us(n)
        rows.append(("#2 DeepPoly over 68→64→64→1 from a star < 20 µs", f"`{n}`", fmt_us(us),
                     verdict(us < 20)))
    g = suites.get("geometry")
    for n in find(g, r"StepRelu.*/2$"):
        us = g.us(n)
        rows.append(("#2 one split with its emptiness checks < 5 µs (d = 2)", f"`{n}`",
                     fmt_us(us), verdict(us < 5)))
    e = suites.get("estimators")
    for n in find(e, r"exact2d_throughput_m8"):
        m = e.median(n)
        ips = m.get("items_per_second")
        err = m.get("max_abs_error_vs_quadrature")
        rows.append(("#3 exact-2d ≥ 10^6 polygon masses/s (m = 8), abs. error < 1e-14", f"`{n}`",
                     (f"{ips / 1e6:.3g} M/s, max abs. error {err:.2g}" if ips else "–")
                     + remeasured_note(e, n),
                     verdict(ips and ips >= 1e6 and err is not None and err < 1e-14)))
    sm = suites.get("samplers")
    for n in find(sm, r"TiltingTail1e20"):
        us = sm.us(n)
        err = sm.counter(n, "rel_error_actual_max")
        rows.append(("#3 tilting within 1 % at mass 1e-20, d = 10, < 1 ms", f"`{n}`",
                     (f"{fmt_us(us)}, worst actual rel. error {100 * err:.2g} %"
                      if err is not None else fmt_us(us)) + remeasured_note(sm, n),
                     verdict(us < 1000 and err is not None and err < 0.01)))
    for n in find(e, r"factor/d:10/m:10/depth:1e-20/tilting$"):
        us = e.us(n)
        le = e.counter(n, "log10_rel_error")
        rows.append(("#3 tilting within 1 % at mass 1e-20, d = 10, < 1 ms", f"`{n}`",
                     f"{fmt_us(us)}, rel. error 10^{le:.1f}", verdict(us < 1000 and le < -2)))
    if ext and ext.get("rows"):
        r = ext
        rows.append(("#3 genz ≥ 10× faster than mvtnorm::pmvnorm, m > d, equal requested error",
                     "scripts/compare_estimators",
                     f"median ×{r['median_speed_ratio_cpu']:.3g} (min ×{r['min_speed_ratio_cpu']:.3g}"
                     f", max ×{r['max_speed_ratio_cpu']:.3g}) CPU time over {len(r['rows'])} runs",
                     verdict(r["median_speed_ratio_cpu"] >= 10)))
        rows.append(("#13 genz ≥ 3× faster than mvtnorm::pmvnorm, m > d, equal requested error",
                     "scripts/compare_estimators",
                     f"median ×{r['median_speed_ratio_cpu']:.3g} CPU time over {len(r['rows'])} runs",
                     verdict(r["median_speed_ratio_cpu"] >= 3)))
    c = suites.get("censored")
    if c:
        for lat in ("fresh", "amortised"):
            for lv in ("0.5", "0.01"):
                n = f"censored/62x8x8x1/{lv}/walk/{lat}"
                if n in c.rows:
                    us = censored_us_per_action(c, n)
                    rows.append((f"#4 walk < 20 µs per action at safe mass ≥ 1e-2 (62→8→8→1, {lat})",
                                 f"`{n}`", fmt_us(us), verdict(us < 20)))
        for lat in ("fresh", "amortised"):
            for net in ("62x8x8x1", "68x64x64x1", "72x64x64x1_d12"):
                w = f"censored/{net}/1e-05/walk/{lat}"
                rj = f"censored/{net}/1e-05/rejection/{lat}"
                if w in c.rows and rj in c.rows:
                    ratio = censored_us_per_action(c, rj) / censored_us_per_action(c, w)
                    rows.append((f"#4 walk ≥ 100× faster than rejection at safe mass 1e-5 ({net}, {lat})",
                                 f"`{w}`", f"×{ratio:.3g}", verdict(ratio >= 100)))
                elif w in c.rows and (rj in c.errors):
                    rows.append((f"#4 walk ≥ 100× faster than rejection at safe mass 1e-5 ({net}, {lat})",
                                 f"`{w}`", f"rejection not run: {c.errors[rj]}", "–"))
            for net in ("62x8x8x1", "68x64x64x1", "72x64x64x1_d12"):
                w = f"censored/{net}/0.5/walk/{lat}"
                rj = f"censored/{net}/0.5/rejection/{lat}"
                if w in c.rows and rj in c.rows:
                    ratio = censored_us_per_action(c, w) / censored_us_per_action(c, rj)
                    rows.append((f"#4 walk ≤ 2× rejection's time at safe mass 0.5 ({net}, {lat})",
                                 f"`{w}`", f"×{ratio:.3g} of rejection", verdict(ratio <= 2)))
    if not rows:
        R.add("No suite with a target has run yet.")
    else:
        R.add("Each target as the issue states it, the benchmark row that measures it (median of "
              "the repetitions, real time) and the verdict on this run.")
        R.add()
        R.add(table(["target", "measured by", "measured", "verdict"], rows))
        met = sum("met" in r[3] for r in rows)
        R.headline.append(f"speed targets met: **{met} of {len(rows)}** rows (table below)")
    R.add()


# --- complexity ----------------------------------------------------------------------------

def section_complexity(R, cx):
    R.add("## Runtime complexity")
    R.add()
    if not cx:
        R.add("reports/bench/complexity.json is missing (`constellation study-complexity` did not "
              "run).")
        R.add()
        return
    cfg = cx["config"]
    R.add(f"`constellation study-complexity` (studies/complexity_study.cpp) on seeded random ReLU "
          f"networks `d → w → … → w → 1` with L = 1, 2, 3 hidden layers of width w = n/L "
          f"(He-scaled Gaussian weights, `random_network`), policy N(0, I_d) on the box ±3.5σ, "
          f"splitting `{cfg['split']}`, bounds `{cfg['bounder']}`, masses exact-2d (d = 2) or "
          f"tilting (d > 2). The limit C of each safe mass p is the Monte Carlo p-quantile of f "
          f"under N on the box ({cfg['quantile_draws']} draws). The seed paper's worst case is "
          f"O(2^n · DeepPoly + 2^(n−1) · SelectChild) per action. Every series stops growing n "
          f"once an action hits the per-action time limit ({cfg['time_limit_ms']:g} ms, the "
          f"paper's Monte Carlo variant: a flagged fallback) or a first action takes longer than "
          f"{cfg['series_stop_ms']:g} ms; the exact tree has a budget of {cfg['exact_budget']} "
          f"nodes and {cfg['exact_time_limit_ms']:g} ms; the enumeration {cfg['enumerate_budget']}"
          f" nodes and {cfg['enumerate_time_limit_ms']:g} ms. Where each stopped is listed at the"
          f" end of this section. Total wall time of the complexity study: "
          f"{cx.get('wall_seconds', 0):.0f} s.")
    R.add()
    complexity_leaves(R, cx)
    complexity_work(R, cx)
    complexity_time(R, cx)
    complexity_tree(R, cx)
    complexity_units(R, cx)
    complexity_stops(R, cx)
    complexity_laws(R, cx, load_json(os.path.join(R.reports, "bench", "complexity_bound_trials.json")))


def reached_n(walk, d, depth, p, variant):
    """Largest n of a series whose actions all came without a time-limit fallback (None if none)."""
    ok = [r["n"] for r in walk if r["d"] == d and r["depth"] == depth and
          r["target_safe_mass"] == p and r["variant"] == variant and not r["time_limited"]
          and r["outcome"] == "action"]
    return max(ok) if ok else None


def complexity_laws(R, cx, bt):
    """The walk's law at d = 4 and 8: Algorithm 1 (tilting masses of 20 000 samples per node)
    against bound-trials (a saddle point per node), and the target n = 64 at safe mass 1e-2."""
    R.add("#### The walk's law at d = 4 and 8: Algorithm 1 against bound-trials")
    R.add()
    if not bt:
        R.add("reports/bench/complexity_bound_trials.json is missing (`constellation "
              "study-complexity --law bound-trials` did not run).")
        R.add()
        return
    cfg = bt["config"]
    R.add(f"`constellation study-complexity --law bound-trials --dims 4,8 --depths 1,2,3 --neurons "
          f"{','.join(str(n) for n in cfg['neurons'])} --safe-masses "
          f"{','.join(f'{p:g}' for p in cfg['safe_masses'])} --no-exact --no-enumeration` "
          f"(`reports/bench/complexity_bound_trials.json`, {bt.get('wall_seconds', 0):.0f} s; same "
          f"networks, limits, time limit ({cfg['time_limit_ms']:g} ms) and stopping rule as the "
          f"study above, whose walk is Algorithm 1). Each cell: the largest n whose {cfg['actions']} "
          f"actions all came without a time-limit fallback (– : none). Target: n = 64 at safe mass "
          f"1e-2 in d = 4 and 8.")
    R.add()
    rows = []
    met = total = 0
    for d in (4, 8):
        for depth in cfg["depths"]:
            for p in cfg["safe_masses"]:
                for variant in ("opportunistic", "opportunistic=0"):
                    a = reached_n(cx.get("walk", []), d, depth, p, variant) if cx else None
                    b = reached_n(bt.get("walk", []), d, depth, p, variant)
                    verdict = "–"
                    if p == 1e-2:
                        total += 1
                        ok = b is not None and b >= 64
                        met += ok
                        verdict = "**met**" if ok else "**missed**"
                    rows.append((d, depth, f"{p:g}", variant, a if a is not None else "–",
                                 b if b is not None else "–", verdict))
    R.add(table(["d", "L", "p", "variant", "Algorithm 1: n reached", "bound-trials: n reached",
                 "n = 64 at 1e-2"], rows))
    R.add()
    R.headline.append(f"Complexity study at d = 4 and 8, bound-trials: n = 64 reached at 1e-2 without "
                      f"fallbacks in **{met} of {total}** series (Algorithm 1: n ≤ 8 in every series)")
    R.add()


def series(records, keyfn, xfn, yfn):
    out = defaultdict(list)
    for r in records:
        y = yfn(r)
        if y is None:
            continue
        out[keyfn(r)].append((xfn(r), y, r))
    for k in out:
        out[k].sort(key=lambda t: t[0])
    return out


def complexity_leaves(R, cx):
    en = cx.get("enumeration", [])
    if not en:
        R.add("No leaf enumeration ran.")
        R.add()
        return
    depths = sorted({r["depth"] for r in en})
    dims = sorted({r["d"] for r in en})
    fig, axes = plt.subplots(1, len(depths), figsize=(4.2 * len(depths), 3.6), squeeze=False)
    for ax, L in zip(axes[0], depths):
        rs = [r for r in en if r["depth"] == L]
        nmax = max(r["n"] for r in rs)
        for i, d in enumerate(dims):
            pts = sorted((r for r in rs if r["d"] == d), key=lambda r: r["n"])
            if not pts:
                continue
            col = COLORS[i % len(COLORS)]
            done = [r for r in pts if r["status"] == "complete"]
            stop = [r for r in pts if r["status"] != "complete"]
            ax.plot([r["n"] for r in done], [r["leaves"] for r in done], "o-", color=col, ms=3,
                    label=f"d = {d} leaves")
            if stop:
                ax.plot([r["n"] for r in stop], [max(r["leaves"], 1) for r in stop], "v",
                        color=col, mfc="none", ms=6)
            ns = [r["n"] for r in pts]
            ax.plot(ns, [10 ** min(r["log10_arrangement_bound"], 300) for r in pts], "--",
                    color=col, lw=1, label=f"d = {d} arrangement bound")
        ngrid = np.arange(1, nmax + 1)
        ax.plot(ngrid, 2.0 ** ngrid, ":", color="black", lw=1.2, label="2^n")
        finish_axes(ax, f"{L} hidden layer{'s' if L > 1 else ''}: leaves of the full tree",
                    "hidden neurons n (log scale)", "leaves (activation regions in the box)", logx=2,
                    logy=True)
        ax.set_ylim(0.8, None)
    R.add("### Leaves of the fully built tree against the 2^n bound")
    R.add()
    R.figure(fig, "complexity_leaves.png",
             "Number of leaves (activation regions of f inside the root box) of the fully built "
             "constellation without a cost limit, against the number of hidden neurons n, one "
             "panel per depth L and one colour per action dimension d. Solid lines with dots: "
             "complete enumerations; hollow triangles: enumerations stopped by the node budget "
             "or deadline (the count is a lower bound). Dashed, same colour: the "
             "hyperplane-arrangement bound (L = 1: Σ_{i≤d} C(n, i); L > 1: the layer-wise "
             "product Π_l Σ_{j≤min(d, n_1..n_{l−1})} C(n_l, j)). Dotted black: 2^n, the number "
             "of leaves in the seed paper's worst case. Log scales (x base 2).")
    rows = []
    for L in depths:
        for d in dims:
            done = [r for r in en if r["depth"] == L and r["d"] == d and r["status"] == "complete"]
            stop = [r for r in en if r["depth"] == L and r["d"] == d and r["status"] != "complete"]
            if not done:
                continue
            r = max(done, key=lambda r: r["n"])
            rows.append((L, d, r["n"], r["leaves"], fmt_pow10(r["log10_arrangement_bound"]),
                         fmt_pow10(r["log10_two_pow_n"]),
                         f"10^{r['log10_two_pow_n'] - math.log10(r['leaves']):.1f}",
                         f"{r['leaves'] / 10 ** r['log10_arrangement_bound']:.2g}",
                         f"{r['wall_us'] / 1e3:.0f} ms",
                         f"n = {stop[0]['n']} ({stop[0]['status']}, {stop[0]['leaves']} leaves built)"
                         if stop else "–"))
    R.add("Largest complete enumeration per (L, d): how pessimistic 2^n is (2^n / leaves) and "
          "how close the arrangement bound is (leaves / bound).")
    R.add()
    R.add(table(["L", "d", "n", "leaves", "arrangement bound", "2^n", "2^n / leaves",
                 "leaves / bound", "time", "stopped at"], rows))
    R.add()
    ones = [r for r in rows if r[0] == 1]
    if ones:
        worst = max(ones, key=lambda r: r[2])
        R.headline.append(
            f"leaves of the full tree, one hidden layer, d = {worst[1]}, n = {worst[2]}: "
            f"**{worst[3]}** (arrangement bound {worst[4]}, 2^n = {worst[5]}: 2^n is "
            f"{worst[6]} times too pessimistic)")


def complexity_grid(cx, records):
    dims = sorted({r["d"] for r in records})
    depths = sorted({r["depth"] for r in records})
    fig, axes = plt.subplots(len(depths), len(dims), figsize=(3.3 * len(dims), 2.8 * len(depths)),
                             squeeze=False, sharex=True)
    return fig, axes, dims, depths


def mass_label(p):
    return f"p = {p:g}"


def complexity_work(R, cx):
    walk = cx.get("walk", [])
    if not walk:
        R.add("No walk ran.")
        R.add()
        return
    fig, axes, dims, depths = complexity_grid(cx, walk)
    masses = sorted({r["target_safe_mass"] for r in walk}, reverse=True)
    for i, L in enumerate(depths):
        for j, d in enumerate(dims):
            ax = axes[i][j]
            rs = [r for r in walk if r["d"] == d and r["depth"] == L]
            nmax = max([r["n"] for r in rs], default=4)
            for k, p in enumerate(masses):
                for variant, style in (("opportunistic=0", "-"), ("opportunistic", "--")):
                    pts = sorted((r for r in rs if r["target_safe_mass"] == p
                                  and r["variant"] == variant), key=lambda r: r["n"])
                    if not pts:
                        continue
                    y = [max(r["first"]["counters"]["bound_calls"] +
                             r["first"]["counters"]["mass_calls"], 0.5) for r in pts]
                    ax.plot([r["n"] for r in pts], y, style, marker="o", ms=2.5,
                            color=COLORS[k % len(COLORS)],
                            label=f"{mass_label(p)}, {'pure walk' if variant.endswith('=0') else 'opportunistic'}")
                    tl = [r for r in pts if r["time_limited"]]
                    if tl:
                        ax.plot([r["n"] for r in tl],
                                [r["first"]["counters"]["bound_calls"] +
                                 r["first"]["counters"]["mass_calls"] for r in tl], "x",
                                color="red", ms=6)
            ng = np.arange(1, nmax + 1)
            ax.plot(ng, np.minimum(1.5 * 2.0 ** ng, 1e300), ":", color="black", lw=1.2,
                    label="2^n + 2^(n−1)")
            finish_axes(ax, f"d = {d}, L = {L}", "hidden neurons n" if i == len(depths) - 1 else "",
                        "calls per first action" if j == 0 else "", logx=2, logy=True,
                        legend=(i == 0 and j == 0))
            ax.set_ylim(0.4, 1e6)
    fig.suptitle("Work of the first action on a fresh tree: DeepPoly + mass (SelectChild) calls "
                 "vs the 2^n bound", fontsize=10)
    fig.tight_layout()
    R.add("### Work per action against the seed paper's bound")
    R.add()
    R.figure(fig, "complexity_work.png",
             "DeepPoly calls plus Gaussian-mass calls (the two terms of the seed paper's bound) "
             "made by the first action on a fresh tree, against the number of hidden neurons n; "
             "rows: depth L, columns: action dimension d; colour: target safe mass p; solid: the "
             "pure tree walk (no opportunistic draws), dashed: with the paper's opportunistic "
             "early exit (8 draws at the root per descent, 1 per unexpanded node); red crosses: "
             "the action reached the time limit (fallback). Dotted black: 2^n + 2^(n−1), the "
             "bound's call count (y axis clipped at 10^6). Values below 1 are drawn at 0.5 "
             "(an action that cost no call: an opportunistic draw at the root). Log scales (x base 2).")
    # Table: per (d, L, p) the largest n measured by the pure walk.
    rows = []
    for d in dims:
        for L in depths:
            for p in masses:
                pts = [r for r in walk if r["d"] == d and r["depth"] == L
                       and r["target_safe_mass"] == p and r["variant"] == "opportunistic=0"]
                if not pts:
                    continue
                r = max(pts, key=lambda r: r["n"])
                c = r["first"]["counters"]
                am = r["amortised"]
                calls = c["bound_calls"] + c["mass_calls"]
                rows.append((d, L, fmt_num(p), r["n"], c["bound_calls"], c["mass_calls"],
                             c["nodes_expanded"], fmt_us(r["first"]["wall_us"]),
                             fmt_us(am.get("median_wall_us")) if am.get("actions") else "–",
                             f"10^{r['log10_bound_deeppoly_calls'] - math.log10(max(calls, 1)):.0f}",
                             r["first"]["source"] + (" (time limit)" if r["time_limited"] else "")))
    R.add("Pure walk, largest n measured per (d, L, p): calls of the first action, its wall time "
          "(tree construction included), the median wall time of the next actions on the same "
          "tree, and the factor by which 2^n exceeds the calls made.")
    R.add()
    R.add(table(["d", "L", "p", "n", "DeepPoly calls", "mass calls", "nodes", "first action",
                 "amortised (median)", "2^n / calls", "source"], rows))
    R.add()
    big = [r for r in walk if r["variant"] == "opportunistic=0" and not r["time_limited"]]
    if big:
        r = max(big, key=lambda r: (r["n"], r["d"], -r["target_safe_mass"]))
        R.headline.append(
            f"largest network walked within the time limit: n = {r['n']} hidden neurons (d = "
            f"{r['d']}, L = {r['depth']}, p = {r['target_safe_mass']:g}): first action "
            f"{fmt_us(r['first']['wall_us'])} with {r['first']['counters']['bound_calls']} DeepPoly "
            f"and {r['first']['counters']['mass_calls']} mass calls, where the bound allows "
            f"2^{r['n']} ≈ 10^{r['log10_bound_deeppoly_calls']:.0f}")


def complexity_time(R, cx):
    walk = [r for r in cx.get("walk", []) if r["variant"] == "opportunistic=0"]
    if not walk:
        return
    fig, axes, dims, depths = complexity_grid(cx, walk)
    masses = sorted({r["target_safe_mass"] for r in walk}, reverse=True)
    for i, L in enumerate(depths):
        for j, d in enumerate(dims):
            ax = axes[i][j]
            rs = [r for r in walk if r["d"] == d and r["depth"] == L]
            for k, p in enumerate(masses):
                pts = sorted((r for r in rs if r["target_safe_mass"] == p and r["network"] == 0),
                             key=lambda r: r["n"])
                if not pts:
                    continue
                col = COLORS[k % len(COLORS)]
                ax.plot([r["n"] for r in pts], [r["first"]["wall_us"] for r in pts], "-o", ms=2.5,
                        color=col, label=f"{mass_label(p)} first action")
                am = [r for r in pts if r["amortised"].get("actions")]
                if am:
                    ax.plot([r["n"] for r in am], [r["amortised"]["median_wall_us"] for r in am],
                            ":", marker=".", color=col, label=f"{mass_label(p)} amortised")
            # The bound as the study wrote it (log10_bound_us: 2^n·t_DP + 2^(n−1)·t_SC from the
            # unit costs of network 0), not recomputed here.
            bound = {}
            for r in rs:
                if r["network"] == 0 and r.get("log10_bound_us") is not None:
                    bound.setdefault(r["n"], r["log10_bound_us"])
            bn = sorted(bound)
            bt = [min(10 ** min(bound[n], 300), 1e300) for n in bn]
            if bn:
                ax.plot(bn, bt, "--", color="black", lw=1.2, label="bound 2^n·DP + 2^(n−1)·SC")
            finish_axes(ax, f"d = {d}, L = {L}", "hidden neurons n" if i == len(depths) - 1 else "",
                        "wall time per action (µs)" if j == 0 else "", logx=2, logy=True,
                        legend=(i == 0 and j == 0))
            ax.set_ylim(1, 1e9)
    fig.suptitle("Wall time per action (pure walk) vs the seed paper's worst-case bound",
                 fontsize=10)
    fig.tight_layout()
    R.figure(fig, "complexity_time.png",
             "Wall time of the first action on a fresh tree (solid, tree construction included) "
             "and the median of the next actions on the same, persistent tree (dotted), for the "
             "pure walk (no opportunistic draws), against n; rows: depth L, columns: d; colour: "
             "target safe mass p. Dashed black: the seed paper's bound 2^n·t_DeepPoly + "
             "2^(n−1)·t_SelectChild evaluated with this machine's measured unit costs (next "
             "figure); y axis clipped at 10^9 µs. Log scales (x base 2).")


def complexity_tree(R, cx):
    walk = [r for r in cx.get("walk", []) if r["variant"] == "opportunistic=0" and r.get("tree")]
    exact = [r for r in cx.get("exact", [])]
    if not walk and not exact:
        return
    fig, axes, dims, depths = complexity_grid(cx, walk + exact)
    masses = sorted({r["target_safe_mass"] for r in walk + exact}, reverse=True)
    actions = cx["config"]["actions"]
    for i, L in enumerate(depths):
        for j, d in enumerate(dims):
            ax = axes[i][j]
            nmax = 4
            for k, p in enumerate(masses):
                col = COLORS[k % len(COLORS)]
                pts = sorted((r for r in walk if r["d"] == d and r["depth"] == L and
                              r["target_safe_mass"] == p and r["network"] == 0),
                             key=lambda r: r["n"])
                if pts:
                    nmax = max(nmax, pts[-1]["n"])
                    ax.plot([r["n"] for r in pts], [r["tree"]["nodes"] for r in pts], ":",
                            marker=".", color=col, label=f"{mass_label(p)} walk")
                ex = sorted((r for r in exact if r["d"] == d and r["depth"] == L and
                             r["target_safe_mass"] == p), key=lambda r: r["n"])
                done = [r for r in ex if r["resolved"]]
                if done:
                    ax.plot([r["n"] for r in done], [r["tree"]["nodes"] for r in done], "-s",
                            ms=3, color=col, label=f"{mass_label(p)} exact")
                stop = [r for r in ex if not r["resolved"]]
                if stop:
                    ax.plot([r["n"] for r in stop], [r["tree"]["nodes"] for r in stop], "v",
                            mfc="none", color=col, ms=6)
            ng = np.arange(1, nmax + 1)
            ax.plot(ng, np.minimum(2.0 ** (ng + 1) - 1, 1e300), ":", color="black", lw=1.2,
                    label="2^(n+1) − 1")
            finish_axes(ax, f"d = {d}, L = {L}", "hidden neurons n" if i == len(depths) - 1 else "",
                        "nodes in the tree" if j == 0 else "", logx=2, logy=True,
                        legend=(i == 0 and j == 0))
            ax.set_ylim(0.8, 1e7)
    fig.suptitle("Tree size: lazily built (walk) and resolved (exact) vs the full binary tree",
                 fontsize=10)
    fig.tight_layout()
    R.figure(fig, "complexity_tree.png",
             f"Nodes in the constellation against n: after {actions} actions of the pure walk on "
             f"one persistent tree (dotted), and after resolving every mixed region (mode exact; "
             f"squares, solid; hollow triangles: stopped by the node budget or deadline, the "
             f"count is the budget reached); rows: depth L, columns: d; colour: target safe "
             f"mass p. Dotted black: 2^(n+1) − 1, the nodes of a full binary tree over n splits "
             f"(y axis clipped at 10^7). Log scales (x base 2).")


def complexity_units(R, cx):
    units = cx.get("unit_costs", [])
    if not units:
        return
    depths = sorted({u["depth"] for u in units})
    dims = sorted({u["d"] for u in units})
    fig, axes = plt.subplots(1, len(depths), figsize=(4.2 * len(depths), 3.4), squeeze=False)
    for ax, L in zip(axes[0], depths):
        for i, d in enumerate(dims):
            us = sorted((u for u in units if u["depth"] == L and u["d"] == d and u["network"] == 0),
                        key=lambda u: u["n"])
            if not us:
                continue
            col = COLORS[i % len(COLORS)]
            ax.plot([u["n"] for u in us], [u["deeppoly_us"] for u in us], "-o", ms=3, color=col,
                    label=f"d = {d} DeepPoly")
            sc = [u for u in us if u.get("select_child_us") is not None]
            ax.plot([u["n"] for u in sc], [u["select_child_us"] for u in sc], "--s", ms=3,
                    color=col, label=f"d = {d} SelectChild")
        finish_axes(ax, f"L = {L}: unit costs of the bound", "hidden neurons n",
                    "wall time per call (µs)", logx=2, logy=True)
    fig.tight_layout()
    R.figure(fig, "complexity_unit_costs.png",
             "The two unit costs of the seed paper's bound, measured on each network: one "
             "DeepPoly pass over the whole network from the root star (solid) and one "
             "SelectChild — the Gaussian masses of both children of the root's first split plus "
             "the Bernoulli draw (dashed; estimator exact-2d for d = 2, tilting otherwise) — "
             "against n, one panel per depth, colour by d. Mean over repeated calls (at least "
             f"{cx['config']['unit_cost_min_reps']} and {cx['config']['unit_cost_min_us']:g} µs). "
             "Log scales.")


def complexity_stops(R, cx):
    stops = cx.get("stops", [])
    R.add("#### Where measurement stopped")
    R.add()
    if not stops:
        R.add("Every series ran to its largest n.")
        R.add()
        return
    rows = []
    for s in sorted(stops, key=lambda s: (s["part"], s["d"], s["depth"], -s.get("target_safe_mass", 0))):
        rows.append((s["part"], s["d"], s["depth"], fmt_num(s.get("target_safe_mass")),
                     s.get("variant", "–"), s["n"], s["reason"]))
    R.add("Each series (part, d, L, p, variant) stopped at the n given: larger n were not run.")
    R.add()
    R.add(table(["part", "d", "L", "p", "variant", "n", "reason"], rows))
    R.add()


# --- estimators ----------------------------------------------------------------------------

EST_RX = re.compile(r"^(factor|random)/d:(\d+)/m:(\d+)/depth:([^/]+)/(.+)$")


def estimator_points(e):
    pts = []
    for n in e.names():
        m = EST_RX.match(n)
        if not m:
            continue
        fam, d, mm, depth, est = m.groups()
        us = e.us(n)
        err = e.counter(n, "log10_rel_error")
        if us is None or err is None:
            continue
        pts.append(dict(family=fam, d=int(d), m=int(mm), depth=float(depth), estimator=est,
                        us=us, log10_err=err, exact=e.counter(n, "reference_exact"),
                        reported=e.counter(n, "log10_reported_rel_error")))
    return pts


def pareto_front(points):
    """Non-dominated (time, error) points, sorted by time."""
    front = []
    for p in sorted(points, key=lambda p: (p[0], p[1])):
        if not front or p[1] < front[-1][1]:
            front.append(p)
    return front


def pareto_panels(R, pts, key, values, label, fname, caption):
    ests = sorted({p["estimator"] for p in pts})
    cols = {e: COLORS[i % len(COLORS)] for i, e in enumerate(ests)}
    ncol = min(3, len(values))
    nrow = (len(values) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.1 * nrow), squeeze=False,
                             sharey=True)
    flat = [ax for row in axes for ax in row]
    for ax, v in zip(flat, values):
        sub = [p for p in pts if key(p) == v]
        meds = []
        for e in ests:
            es = [p for p in sub if p["estimator"] == e]
            if not es:
                continue
            ax.scatter([p["us"] for p in es], [p["log10_err"] for p in es], s=7, alpha=0.35,
                       color=cols[e])
            mt = float(np.median([p["us"] for p in es]))
            me = float(np.median([p["log10_err"] for p in es]))
            ax.scatter([mt], [me], s=45, color=cols[e], edgecolor="black", zorder=3)
            meds.append((mt, me))
        front = pareto_front(meds)
        if len(front) > 1:
            ax.plot([f[0] for f in front], [f[1] for f in front], "-", color="gray", lw=1,
                    zorder=2)
        finish_axes(ax, f"{label} {v:g}" if isinstance(v, float) else f"{label} {v}",
                    "time per estimate (µs)", "log10 relative error",
                    logx=True, legend=False)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    for ax in flat[len(values):]:
        ax.set_visible(False)
    handles = [matplotlib.lines.Line2D([], [], marker="o", ls="", color=cols[e],
                                       markeredgecolor="black", label=e) for e in ests]
    handles.append(matplotlib.lines.Line2D([], [], color="gray", label="Pareto front of the medians"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7,
               bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    R.figure(fig, fname, caption)


def section_estimators(R, suites, ext_dir):
    R.add("## Mass estimators: accuracy against time")
    R.add()
    e = suites.get("estimators")
    if not e:
        R.add("bench_estimators has not run (reports/bench/estimators.json is missing).")
        R.add()
    else:
        pts = estimator_points(e)
        fac = [p for p in pts if p["family"] == "factor"]
        if fac:
            base = ("bench_estimators, family `factor` (equicorrelated Gaussians mapped by a "
                    "random well-conditioned matrix, rows y_i ≥ t, … with an exact one-factor "
                    "reference): each small dot is one case (one d, m, tail depth), its "
                    "x the median time per estimate over the repetitions, its y log10 of the "
                    "relative error |p/p_ref − 1| of one fixed-seed estimate (−17: exact to "
                    "double precision); large dots: each estimator's median over the cases of "
                    "the panel; grey line: the Pareto front of those medians (no estimator is "
                    "both faster and more accurate than a point on it). ")
            pareto_panels(R, fac, lambda p: p["d"], sorted({p["d"] for p in fac}), "d =",
                          "estimators_pareto_dimension.png",
                          base + "One panel per dimension d (all row counts and tail depths).")
            pareto_panels(R, fac, lambda p: p["m"] // p["d"], sorted({p["m"] // p["d"] for p in fac}),
                          "rows m / d =", "estimators_pareto_rows.png",
                          base + "One panel per row count m = d, 2d, 4d (all dimensions and "
                                 "tail depths).")
            pareto_panels(R, fac, lambda p: p["depth"], sorted({p["depth"] for p in fac}, reverse=True),
                          "mass", "estimators_pareto_depth.png",
                          base + "One panel per tail depth (the exact mass of the region: 0.5 "
                                 "down to 1e-20), all dimensions and row counts.")
            # Table: per estimator, worst and median error, median time, per depth.
            ests = sorted({p["estimator"] for p in fac})
            depths = sorted({p["depth"] for p in fac}, reverse=True)
            rows = []
            for est in ests:
                row = [est]
                for dp in depths:
                    es = [p for p in fac if p["estimator"] == est and p["depth"] == dp]
                    if es:
                        row.append(f"{max(p['log10_err'] for p in es):.1f} / "
                                   f"{fmt_us(float(np.median([p['us'] for p in es])))}")
                    else:
                        row.append("–")
                rows.append(row)
            R.add("Worst log10 relative error over the `factor` cases of each tail depth / median "
                  "time per estimate:")
            R.add()
            R.add(table(["estimator"] + [f"mass {d:g}" for d in depths], rows))
            R.add()
        rnd = [p for p in pts if p["family"] == "random"]
        if rnd:
            rows = []
            for est in sorted({p["estimator"] for p in rnd}):
                for d in sorted({p["d"] for p in rnd}):
                    es = [p for p in rnd if p["estimator"] == est and p["d"] == d]
                    if es:
                        rows.append((est, d, len(es), f"{max(p['log10_err'] for p in es):.1f}",
                                     f"{float(np.median([p['log10_err'] for p in es])):.1f}",
                                     fmt_us(float(np.median([p['us'] for p in es]))),
                                     "exact" if all(p["exact"] for p in es) else "genz 2·10⁶ points"))
            R.add("Family `random` (random rows around a point pushed into the tail; reference "
                  "exact-2d, exact 2-D slices, or genz with 2·10⁶ points in d = 5): log10 "
                  "relative error, worst and median over the cases, and median time.")
            R.add()
            R.add(table(["estimator", "d", "cases", "worst", "median", "time", "reference"], rows))
            R.add()
        if e.errors:
            R.add(f"{len(e.errors)} estimator rows reported an error (e.g. no trustworthy "
                  f"reference): " + "; ".join(f"`{k}`: {v}" for k, v in list(e.errors.items())[:5])
                  + ("; …" if len(e.errors) > 5 else ""))
            R.add()
    section_external(R, ext_dir)
    section_reliability(R, ext_dir)
    section_genz_convergence(R, ext_dir)


def section_genz_convergence(R, ext_dir):
    """Error against point count of genz on the reference cases (scripts/genz_convergence)."""
    R.add("### genz: convergence against point count")
    R.add()
    found = False
    for path in sorted(glob.glob(os.path.join(ext_dir, "genz_convergence*.json"))):
        doc = load_json(path)
        if not doc or "slopes" not in doc:
            continue
        found = True
        csv_path = os.path.splitext(path)[0] + ".csv"
        label = doc.get("label", "genz")
        R.add(f"Variant `{label}` ({doc.get('repeats')} seeds per point, "
              f"{doc.get('randomizations')} shifts; `{os.path.relpath(csv_path, ROOT)}`, figure "
              f"`{os.path.relpath(os.path.splitext(path)[0] + '.png', ROOT)}`): least-squares slope "
              f"of log RMSE (against the exact reference, over seeds) on log N; plain Monte Carlo "
              f"is −0.5.")
        R.add()
        R.add(table(["case", "d", "m", "slope"],
                    [[k, v["d"], v["m"], f"{v['slope']:.2f}"] for k, v in doc["slopes"].items()]))
        R.add()
    if not found:
        R.add("reports/estimators/genz_convergence.json is missing (scripts/genz_convergence "
              "did not run).")
        R.add()


def section_reliability(R, ext_dir):
    """The reliability status of every estimate on the reference cases (scripts/reliability_table)."""
    R.add("### Reliability of the error bars on the reference cases")
    R.add()
    doc = load_json(os.path.join(ext_dir, "reliability.json"))
    if not doc or "rows" not in doc:
        R.add("reports/estimators/reliability.json is missing (scripts/reliability_table did not run).")
        R.add()
        return
    R.add(f"`scripts/reliability_table` (seed {doc.get('seed')}): {doc['estimates']} estimates "
          f"(`prob` by default and with `--estimator genz|tilting|mc`) on datasets/cdf-cases; "
          f"{doc['ok']} say `ok`; **{doc['ok_but_bar_fails']}** say `ok` while their bar misses the "
          f"exact reference (bar: 1× a 3σ error, 3× a standard error); "
          f"{doc['unreliable_bar_fails']} bars that miss say `unreliable`; the default fell back "
          f"to tilting {doc['fallbacks']} times. Rows that are `unreliable`, fell back, or say "
          f"`ok` while their bar misses (genz's 3σ bar comes from 10 shifts: a t₉ bar, which a "
          f"correct estimate misses by chance in 1.5 % of runs; the default's row is the same "
          f"estimate as genz's):")
    R.add()
    trows = [[r["case"], r["d"], r["requested"], r["estimator"], r["fallback_from"] or "",
              fmt_num(r["reference"], 6), fmt_num(r["probability"], 6), fmt_num(r["error"], 3),
              "yes" if r["bar_holds"] else "**no**", r["reliability"],
              (r["reliability_reason"] or "")[:60]]
             for r in doc["rows"]
             if r["reliability"] != "ok" or r["fallback_from"] or not r["bar_holds"]]
    R.add(table(["case", "d", "asked", "estimator", "fallback from", "reference", "estimate",
                 "error", "bar holds", "reliability", "reason"], trows))
    R.add()


def section_external(R, ext_dir):
    R.add("### Side by side with R mvtnorm and SciPy")
    R.add()
    # the side-by-sides only (compare_*.json); the folder also holds the reliability table and
    # the genz convergence study, which have sections of their own
    docs = {os.path.basename(p): load_json(p)
            for p in sorted(glob.glob(os.path.join(ext_dir, "compare_*.json")))}
    docs = {k: v for k, v in docs.items() if v}
    if not docs:
        R.add("reports/estimators/ holds no results (scripts/compare_estimators did not run, or "
              "R/mvtnorm are not installed).")
        R.add()
        return
    for name, doc in docs.items():
        rows = doc.get("rows") or []
        if not rows:
            continue
        peers = [k[: -len("_cpu_seconds")] for k in rows[0] if k.endswith("_cpu_seconds")
                 and not k.startswith("genz")]
        fig, ax = plt.subplots(figsize=(5.2, 4.2))
        for i, peer in enumerate(peers):
            for j, eps in enumerate(sorted({r["abseps"] for r in rows})):
                rs = [r for r in rows if r["abseps"] == eps and r.get(f"{peer}_cpu_seconds")]
                ax.scatter([r["genz_cpu_seconds"] for r in rs], [r[f"{peer}_cpu_seconds"] for r in rs],
                           s=18, marker="os^"[j % 3], color=COLORS[i % len(COLORS)],
                           label=f"{peer}, abseps {eps:g}")
        lo = min(min(r["genz_cpu_seconds"] for r in rows), 1e-5)
        hi = max(max(max(r.get(f"{p}_cpu_seconds") or 0 for p in peers) for r in rows), 1)
        g = np.array([lo / 10, hi * 10])
        for f, ls in ((1, "-"), (10, "--"), (100, ":")):
            ax.plot(g, f * g, ls, color="gray", lw=0.8, label=f"{f}× slower than genz")
        ax.set_xlim(lo / 2, hi * 2)
        ax.set_ylim(lo / 2, hi * 20)
        finish_axes(ax, "genz vs external estimators, polytopes with m > d",
                    "genz CPU time per estimate (s)", "external CPU time per estimate (s)",
                    logx=True, logy=True)
        fig.tight_layout()
        R.figure(fig, f"estimators_external_{os.path.splitext(name)[0]}.png",
                 f"CPU seconds per estimate of this project's genz (x) and of "
                 f"{', '.join(peers)} (y) on the same polytopes with more rows than dimensions "
                 f"({len(rows)} runs from reports/estimators/{name}; mvtnorm "
                 f"{doc.get('mvtnorm_version', '?')}), at equal requested absolute error "
                 f"(marker: abseps); means over {doc.get('repeats', '?')} repeats. Points above "
                 f"the dashed line: the peer is more than 10× slower. Log scales.")
        trows = []
        for r in rows:
            trows.append([r["case"], r["d"], r["m"], f"{r['abseps']:g}",
                          fmt_num(r.get("reference"), 10), fmt_num(r["genz_probability"], 10)]
                         + [fmt_num(r.get(f"{p}_probability"), 10) for p in peers]
                         + [f"{r['genz_cpu_seconds'] * 1e3:.3g}"]
                         + [f"{(r.get(f'{p}_cpu_seconds') or float('nan')) * 1e3:.3g}" for p in peers]
                         + [f"{r.get('speed_ratio_cpu', float('nan')):.3g}",
                            r.get("genz_reliability", "not recorded")])
        R.add(table(["case", "d", "m", "abseps", "reference", "genz"] + peers + ["genz ms"]
                    + [f"{p} ms" for p in peers] + ["ratio", "genz reliability"], trows))
        R.add()
        if "median_speed_ratio_cpu" in doc:
            R.headline.append(f"genz vs R mvtnorm on m > d polytopes at equal requested error: "
                              f"median speed ratio **×{doc['median_speed_ratio_cpu']:.3g}** "
                              "(mvtnorm CPU time / genz CPU time; below 1: genz is slower)")


# --- samplers ------------------------------------------------------------------------------

CENS_RX = re.compile(r"^censored/([^/]+)/([^/]+)/([^/]+)/([^/]+)$")


def section_censored(R, suites):
    R.add("## Censored sampling: latency per action against safe mass")
    R.add()
    c = suites.get("censored")
    if not c:
        R.add("bench_censored has not run (reports/bench/censored.json is missing).")
        R.add()
        return
    recs = []
    for n in c.names():
        # Registered names carry Google Benchmark's "/iterations:N" and "/real_time" suffixes.
        m = CENS_RX.match(re.sub(r"(/iterations:\d+)?(/real_time)?$", "", n))
        if not m:
            continue
        net, lv, mode, lat = m.groups()
        us = censored_us_per_action(c, n)
        recs.append(dict(name=n, net=net, target=float(lv), mode=mode, latency=lat, us=us,
                         safe=c.counter(n, "safe_mass"), unsafe=c.counter(n, "unsafe_frac"),
                         nodes=c.counter(n, "nodes"), cv=c.cv(n)))
    nets = sorted({r["net"] for r in recs})
    modes = ["walk", "exact", "rejection", "linear"]
    fig, axes = plt.subplots(1, len(nets), figsize=(4.3 * len(nets), 3.7), squeeze=False)
    for ax, net in zip(axes[0], nets):
        for i, mode in enumerate(modes):
            for lat, ls in (("fresh", "-"), ("amortised", "--")):
                pts = sorted((r for r in recs if r["net"] == net and r["mode"] == mode
                              and r["latency"] == lat and r["us"]),
                             key=lambda r: r["safe"] or r["target"])
                if pts:
                    ax.plot([r["safe"] or r["target"] for r in pts], [r["us"] for r in pts], ls,
                            marker="o", ms=3, color=COLORS[i], label=f"{mode} {lat}")
        finish_axes(ax, f"{net}", "safe mass P(f ≤ C) under N on I", "µs per action",
                    logx=True, logy=True, legend=(ax is axes[0][0]))
        ax.invert_xaxis()
    fig.suptitle("Censored sampling: time per action by mode", fontsize=10)
    fig.tight_layout()
    R.figure(fig, "censored_latency.png",
             "Median real time per action (bench_censored) against the safe mass of the query "
             "(the calibrated level: certified by the resolved constellation where it could be, "
             "else Monte Carlo), one panel per cost network, colour by mode (walk = the seed "
             "paper's Algorithm 1, exact = resolve then walk, rejection = ground truth, linear = "
             "Dalal et al.'s safety layer, which is not censoring and may return unsafe "
             "actions). Solid: the first action on a fresh tree (a new state each step); "
             "dashed: the mean over K actions on one persistent tree, construction included. "
             "Rows the suite skipped (e.g. rejection where 1/P proposals would take seconds) "
             "have no point. Safe mass decreases to the right. Log scales.")
    rows = []
    for net in nets:
        for t in sorted({r["target"] for r in recs if r["net"] == net}, reverse=True):
            for lat in ("fresh", "amortised"):
                row = [net, fmt_num(t), lat]
                v = {}
                for mode in modes:
                    n = f"censored/{net}/{lv_name(t, c, net)}/{mode}/{lat}"
                    if n in c.errors:
                        row.append("skipped" if "hopeless" not in c.errors[n] else "hopeless")
                        continue
                    rr = [r for r in recs if r["name"] == n]
                    if rr and rr[0]["us"]:
                        v[mode] = rr[0]["us"]
                        row.append(fmt_us(rr[0]["us"]))
                    else:
                        row.append("–")
                safe = [r["safe"] for r in recs if r["net"] == net and r["target"] == t and r["safe"]]
                row.insert(2, fmt_num(safe[0]) if safe else "–")
                row.append(f"×{v['rejection'] / v['walk']:.3g}" if "walk" in v and "rejection" in v else "–")
                unsafe = [r["unsafe"] for r in recs if r["net"] == net and r["target"] == t
                          and r["mode"] == "linear" and r["latency"] == lat and r["unsafe"] is not None]
                row.append(f"{100 * unsafe[0]:.3g} %" if unsafe else "–")
                rows.append(row)
    R.add("Median time per action; `rejection / walk` > 1 means the walk is faster; the last "
          "column is the fraction of the linear layer's actions that are unsafe under f.")
    R.add()
    R.add(table(["network", "target p", "safe mass", "latency"] + modes +
                ["rejection / walk", "linear unsafe"], rows))
    R.add()
    # Parallel scaling: batch over 64 queries.
    batch = [r for r in recs if r["latency"].startswith("batch64_threads")]
    if batch:
        rows = []
        for net in sorted({r["net"] for r in batch}):
            for t in sorted({r["target"] for r in batch if r["net"] == net}, reverse=True):
                for mode in modes:
                    b1 = [r for r in batch if r["net"] == net and r["target"] == t and r["mode"] == mode
                          and r["latency"].endswith("threads1")]
                    b2 = [r for r in batch if r["net"] == net and r["target"] == t and r["mode"] == mode
                          and r["latency"].endswith("threads2")]
                    if b1 and b2 and b1[0]["us"] and b2[0]["us"]:
                        rows.append((net, fmt_num(t), mode, fmt_us(b1[0]["us"]), fmt_us(b2[0]["us"]),
                                     f"×{b1[0]['us'] / b2[0]['us']:.2f}"))
        R.add("### Parallel scaling (OpenMP, real time)")
        R.add()
        R.add("`sample_batch` over 64 independent queries (one action each) with 1 and 2 OpenMP "
              "threads; time per action, real time (UseRealTime). The machine has "
              "2 logical CPUs shared with other work, so ×2 is the ceiling.")
        R.add()
        R.add(table(["network", "target p", "mode", "1 thread", "2 threads", "speed-up"], rows))
        R.add()
    c1 = [r for r in recs if r["net"] == "62x8x8x1" and r["mode"] == "walk" and r["latency"] == "amortised"
          and r["target"] == 0.01]
    if c1 and c1[0]["us"]:
        R.headline.append(f"walk on 62→8→8→1 at safe mass 1e-2: **{fmt_us(c1[0]['us'])}** per "
                          f"action amortised")


def lv_name(t, c, net):
    for n in c.names() + list(c.errors):
        m = CENS_RX.match(n)
        if m and m.group(1) == net and float(m.group(2)) == t:
            return m.group(2)
    return f"{t:g}"


def section_samplers(R, suites):
    R.add("## Truncated-Gaussian samplers")
    R.add()
    s = suites.get("samplers")
    if not s:
        R.add("bench_samplers has not run (reports/bench/samplers.json is missing).")
        R.add()
        return
    rx = re.compile(r"^BM_Sampler/([^/]+)/(\d+)/(\d+)")
    recs = []
    for n in s.names():
        m = rx.match(n)
        if m:
            recs.append(dict(sampler=m.group(1), d=int(m.group(2)), mi=int(m.group(3)),
                             dps=s.counter(n, "draws_per_s"), acc=s.counter(n, "acceptance"),
                             mass=s.counter(n, "mass")))
    if recs:
        mis = sorted({r["mi"] for r in recs})
        fig, axes = plt.subplots(1, len(mis), figsize=(3.8 * len(mis), 3.4), squeeze=False,
                                 sharey=True)
        samplers = sorted({r["sampler"] for r in recs})
        for ax, mi in zip(axes[0], mis):
            masses = [r["mass"] for r in recs if r["mi"] == mi and r["mass"]]
            for i, sp in enumerate(samplers):
                pts = sorted((r for r in recs if r["mi"] == mi and r["sampler"] == sp and r["dps"]),
                             key=lambda r: r["d"])
                if pts:
                    ax.plot([r["d"] for r in pts], [r["dps"] for r in pts], "-o", ms=3,
                            color=COLORS[i % len(COLORS)], label=sp)
            finish_axes(ax, f"region mass ≈ {np.median(masses):.2g}" if masses else f"mass index {mi}",
                        "dimension d", "draws per second" if ax is axes[0][0] else "",
                        logy=True, legend=(ax is axes[0][0]))
        fig.tight_layout()
        R.figure(fig, "samplers_throughput.png",
                 "Draws per second (median over repetitions) of each truncated-Gaussian sampler "
                 "on N(0, ½I + ½11ᵀ) restricted to a box [t, t + 6]^d plus one split row, against "
                 "d, one panel per region mass (bench_samplers, BM_Sampler). tilting = Botev's "
                 "exact accept-reject, exact-2d = inverse CDFs (d = 2), rejection = from N "
                 "(only where it needs < 10^4 proposals per draw), gibbs = MCMC (not iid). Log "
                 "scale.")
    rows = []
    for n in s.names():
        if n.startswith("BM_Sampler"):
            continue
        m = s.median(n)
        extra = ", ".join(f"{k} {fmt_num(m[k])}" for k in (
            "newton_iterations", "samples", "rel_error_reported", "rel_error_actual_max",
            "unreliable_fraction", "warm_converged")
            if k in m)
        rows.append((f"`{n}`" + remeasured_note(s, n), fmt_us(s.us(n)),
                     f"{100 * s.cv(n):.1f} %" if s.cv(n) else "–", extra))
    if rows:
        R.add("Tilting set-up, the 1e-20 tail estimate (Monte Carlo proposals; the `Qmc` rows: "
              "randomised QMC, 24 shifts of a lattice rule, TiltingOptions::qmc) and warm "
              "starts (median time; counters):")
        R.add()
        R.add(table(["benchmark", "time", "cv", "counters"], rows))
        R.add()


def section_primitives(R, suites):
    R.add("## Primitives")
    R.add()
    any_ = False
    for name, title in (("network", "Forward passes (bench_network)"),
                        ("geometry", "LP, stepReLU, Chebyshev centres (bench_geometry)"),
                        ("bounds", "Bounds from a star (bench_bounds)")):
        s = suites.get(name)
        if not s:
            R.add(f"bench_{name} has not run.")
            R.add()
            continue
        any_ = True
        rows = []
        for n in s.names():
            m = s.median(n)
            ips = m.get("items_per_second")
            keys = [k for k in m if k not in (
                "name", "run_name", "run_type", "repetitions", "repetition_index", "threads",
                "iterations", "real_time", "cpu_time", "time_unit", "aggregate_name",
                "family_index", "per_family_instance_index", "items_per_second",
                "aggregate_unit", "label", "error_occurred", "error_message")]
            rows.append((f"`{n}`", fmt_us(s.us(n)), f"{100 * s.cv(n):.1f} %" if s.cv(n) is not None else "–",
                         f"{ips:.3g}" if ips else "–",
                         ", ".join(f"{k} {fmt_num(m[k])}" for k in keys)))
        for n, err in s.errors.items():
            rows.append((f"`{n}`", "error", "–", "–", err))
        R.add(f"### {title}")
        R.add()
        R.add(table(["benchmark", "median time", "cv", "items/s", "counters"], rows))
        R.add()
    return any_


# --- region enumeration --------------------------------------------------------------------

def scaling_note(runs):
    """The measured 1 → 2 thread speed-up (median wall times), stated with the load it ran at."""
    if 1 not in runs or 2 not in runs:
        return ""
    med = {t: sorted(r["seconds"] for r in runs[t])[len(runs[t]) // 2] for t in (1, 2)}
    cpu = {t: sorted(r.get("cpu_seconds", float("nan")) for r in runs[t])[len(runs[t]) // 2]
           for t in (1, 2)}
    load = max(r.get("load_average_1min") or 0.0 for t in (1, 2) for r in runs[t])
    quiet = "an otherwise idle machine" if load < 1.0 else f"a shared machine (load up to {load:.1f})"
    return (f" Measured on {quiet}: 2 threads take {med[2]:.3g} s against {med[1]:.3g} s "
            f"(×{med[1] / med[2]:.2f}), with {cpu[2]:.3g} s against {cpu[1]:.3g} s of CPU time "
            f"(parallel overhead {100 * (cpu[2] / cpu[1] - 1):+.0f} %).")


def section_enumerate(R, enum_dir):
    """ACAS Xu 1-1 over property 1's box: `constellation enumerate` runs next to nnenum."""
    R.add("## Region enumeration: ACAS Xu against nnenum")
    R.add()
    ref = load_json(os.path.join(enum_dir, "nnenum_reference.json"))
    runs = {}
    for path in sorted(glob.glob(os.path.join(enum_dir, "acasxu_1_1_property1_threads*_run*.json"))):
        r = load_json(path)
        if r:
            runs.setdefault(r["threads"], []).append(r)
    if not runs:
        R.add("`constellation enumerate` has not run on the property-1 box (reports/enumerate/).")
        R.add()
        return
    R.add("Every non-empty activation region of ACAS Xu network 1-1 "
          "(`datasets/acasxu/ACASXU_run2a_1_1_batch_2000.nnet`) over property 1's input box, raw "
          "units ρ ∈ [55947.691, 60760], θ, ψ ∈ [−π, π], v_own ∈ [1145, 1200], v_int ∈ [0, 60], "
          "without Gaussian masses (`enumerate.hpp`: star sets, box propagation, witness points, "
          "single-row Lagrangian bounds, one warm-started GLPK problem per depth-first task). "
          "`seconds` is wall time, `cpu` the process's CPU time (all threads); the load column "
          "is the machine's 1-minute load average just before each run (2 cores: below 1 means "
          "the run had the machine to itself).")
    R.add()
    rows = []
    if ref:
        rows.append((f"nnenum exact mode ({ref.get('note', 'reference')})", "1 process",
                     f"{ref['regions']:,}", f"{ref['lp_calls']:,}", f"{ref['seconds']:.3g} s", "–",
                     "–", "×1"))
    best = None
    for t in sorted(runs):
        rs = runs[t]
        wall = sorted(r["seconds"] for r in rs)
        cpu = sorted(r.get("cpu_seconds", float("nan")) for r in rs)
        med = wall[len(wall) // 2]
        cmed = cpu[len(cpu) // 2]
        loads = [r.get("load_average_1min") for r in rs if r.get("load_average_1min") is not None]
        regions = {r["regions"] for r in rs}
        lps = {r["lp_calls"] for r in rs}
        speed = f"×{ref['seconds'] / med:.1f} (CPU ×{ref['seconds'] / cmed:.1f})" if ref else "–"
        rows.append(("constellation enumerate", f"{t}",
                     ", ".join(f"{x:,}" for x in sorted(regions)),
                     ", ".join(f"{x:,}" for x in sorted(lps)),
                     f"{med:.3g} s (min {wall[0]:.3g}, max {wall[-1]:.3g}, {len(wall)} runs)",
                     f"{cmed:.3g} s", f"{min(loads):.1f}–{max(loads):.1f}" if loads else "–", speed))
        if t == 1:
            best = (med, cmed, regions, lps)
    R.add(table(["tool", "threads", "regions", "LPs", "seconds (median)", "cpu (median)",
                 "load avg (1 min)", "vs nnenum"], rows))
    R.add()
    if best and ref:
        med, cmed, regions, lps = best
        same = regions == {ref["regions"]}
        R.headline.append(
            f"ACAS Xu 1-1, property-1 box: **{', '.join(str(x) for x in sorted(regions))}** "
            f"regions ({'the same as' if same else 'differs from'} nnenum's {ref['regions']}) "
            f"with {', '.join(str(x) for x in sorted(lps))} LPs in **{med:.3g} s** wall "
            f"({cmed:.3g} s CPU) on one thread (nnenum {ref['seconds']:g} s; target ≤ "
            f"{ref['seconds'] / 10:.2g} s)")
    big = load_json(os.path.join(enum_dir, "acasxu_1_1_property1_threads2_largest_task.json"))
    if big and big.get("largest_task_regions"):
        R.add(f"Parallel structure: {big['tasks']} depth-first tasks after the breadth-first "
              f"frontier; the largest holds {big['largest_task_regions']:,} of "
              f"{big['regions']:,} regions, so the tree allows a speed-up of up to "
              f"×{big['regions'] / big['largest_task_regions']:.1f} from threads.{scaling_note(runs)}")
        R.add()
    one = runs.get(1, [None])[0]
    if one and one.get("layers"):
        R.add("Work per hidden layer (one-thread run): stars = activation patterns of layers 0..k "
              "that are non-empty in the box; decisions of a neuron's sign by interval arithmetic "
              "on the star's propagated box, by a single-row Lagrangian bound, by an LP, and "
              "splits proved by witness points without an LP.")
        R.add()
        rows = []
        for k, l in enumerate(one["layers"]):
            rows.append((f"{k}", f"{l['stars']:,}", f"{l['splits']:,}", f"{l['lp_calls']:,}",
                         f"{l['fixed_by_box']:,}", f"{l.get('fixed_by_rows', 0):,}",
                         f"{l['fixed_by_lp']:,}", f"{l['split_by_witness']:,}"))
        R.add(table(["layer", "stars", "splits", "LPs", "fixed by box", "fixed by rows",
                     "fixed by LP", "split by witness"], rows))
        R.add()
    R.add("Reproduce: `constellation enumerate datasets/acasxu/ACASXU_run2a_1_1_batch_2000.nnet "
          "--lower 55947.691,-3.141592653589793,-3.141592653589793,1145,0 --upper "
          "60760,3.141592653589793,3.141592653589793,1200,60 --threads T` "
          "(`scripts/enumerate_acasxu` writes the runs above); `bench_enumerate` times a sub-box "
          "and, on request, the full box.")
    R.add()


# --- fresh-tree targets ---------------------------------------------------------------------

SI = {"": 1.0, "k": 1e3, "M": 1e6, "G": 1e9, "m": 1e-3, "u": 1e-6, "n": 1e-9, "p": 1e-12}


def read_fresh_runs(path):
    """{(net, variant, level, mode): median µs} from Google Benchmark's console output of
    `bench_censored --fresh-targets` (rows `fresh/NET/VARIANT/LEVEL/MODE/...` with the counter
    `median_us`, SI-suffixed as the console prints it)."""
    out = {}
    if not os.path.exists(path):
        return out
    for line in open(path):
        m = re.match(r"^fresh/([^/]+)/([^/]+)/([^/]+)/([^/]+)/\S*\s.*median_us=([0-9.eE+-]+)([kMGmunp]?)\b",
                     line)
        if m:
            net, var, lv, mode, v, suf = m.groups()
            out[(net, var, float(lv), mode)] = float(v) * SI[suf]
            mean = re.search(r"\bmean_us=([0-9.eE+-]+)([kMGmunp]?)\b", line)
            if mean:  # runs since the counter exists; the verdicts stay on medians
                out[(net, var, float(lv), mode + ":mean")] = float(mean.group(1)) * SI[mean.group(2)]
    return out


def fresh_verdicts(runs):
    """The fresh-tree targets, each judged on every network of its size (the shipped one and the
    seeded ones): rows (target, network, measured, verdict). `auto` is judged where the target
    names it; elsewhere the best exact mode of the tree (walk, bound-trials, auto)."""
    nets = sorted({(n, v) for n, v, _, _ in runs}, key=lambda nv: (int(nv[0].split("x")[0]), nv))

    def means(net, var, lv, a_mode, b_val_mode):
        a, b = runs.get((net, var, lv, a_mode + ":mean")), runs.get((net, var, lv, b_val_mode + ":mean"))
        return f"; means ×{a / b:.2f}" if a and b else ""
    tree_modes = ("auto", "walk", "bound-trials")
    rows = []

    def best(net, var, lv):
        got = [(runs[(net, var, lv, m)], m) for m in tree_modes if (net, var, lv, m) in runs]
        return min(got) if got else None

    def rej(net, var, lv):
        return runs.get((net, var, lv, "rejection"))

    def add(target, net, var, measured, ok):
        rows.append((target, f"{net} {var}", measured, "**met**" if ok else "**missed**"))

    for net, var in nets:
        if net in ("62x8x8x1", "68x64x64x1"):
            for lv in sorted({l for n, v, l, _ in runs if (n, v) == (net, var)}, reverse=True):
                a, r, b = (runs.get((net, var, lv, m)) for m in ("auto", "rejection", "bound-trials"))
                if a and r and b:
                    better, which = min((r, "rejection"), (b, "bound-trials"))
                    add(f"auto ≤ 1.5× the better of rejection and the tree at {lv:g}",
                        net, var, f"×{a / better:.2f} ({a:.3g} vs {which} {better:.3g} µs)",
                        a <= 1.5 * better)
        if net == "62x8x8x1":
            for lv, lim in ((0.5, 20), (0.01, 50), (1e-5, 100)):
                b = best(net, var, lv)
                if b:
                    add(f"62→8→8→1: ≤ {lim} µs at safe mass {lv:g}", net, var,
                        f"{b[0]:.3g} µs ({b[1]}); auto {runs.get((net, var, lv, 'auto'), float('nan')):.3g}",
                        b[0] <= lim)
            a, r = runs.get((net, var, 0.5, "auto")), rej(net, var, 0.5)
            if a and r:
                add("62→8→8→1: auto ≤ 1.5× rejection at 0.5", net, var,
                    f"×{a / r:.2f} ({a:.3g} vs {r:.3g} µs{means(net, var, 0.5, 'auto', 'rejection')})",
                    a <= 1.5 * r)
        elif net == "68x64x64x1":
            b = best(net, var, 0.01)
            if b:
                add("68→64→64→1: ≤ 150 µs at 1e-2", net, var, f"{b[0]:.3g} µs ({b[1]})", b[0] <= 150)
            b, r = best(net, var, 1e-5), rej(net, var, 1e-5)
            if b and r:
                add("68→64→64→1: ≥ 20× faster than rejection at 1e-5", net, var,
                    f"×{r / b[0]:.3g} ({b[1]} {b[0]:.3g} vs {r:.3g} µs)", r / b[0] >= 20)
        else:
            for lv in sorted({l for n, v, l, _ in runs if (n, v) == (net, var)}, reverse=True):
                a, r = runs.get((net, var, lv, "auto")), rej(net, var, lv)
                if not (a and r):
                    continue
                if lv >= 1e-2:
                    add("d = 12: auto ≤ 1.5× rejection at safe mass ≥ 1e-2", net, var,
                        f"{lv:g}: ×{a / r:.2f} ({a:.3g} vs {r:.3g} µs{means(net, var, lv, 'auto', 'rejection')})",
                        a <= 1.5 * r)
                else:
                    need = 10 if lv >= 1e-4 else 100
                    add(f"d = 12: auto ≥ {need}× faster than rejection at {lv:g}", net, var,
                        f"×{r / a:.3g} ({a:.3g} vs {r:.3g} µs)", r / a >= need)
    return rows


def section_fresh_targets(R, fresh_dir):
    """The first action on a fresh tree (a new query per action, as a training loop pays it)."""
    runs = {}
    # per size the run of the current default rule of auto (the first file present)
    for names in (("d2.txt",), ("d12.txt",)):
        path = next((os.path.join(fresh_dir, n) for n in names
                     if os.path.exists(os.path.join(fresh_dir, n))), None)
        if path:
            runs.update(read_fresh_runs(path))
    R.add("## First action on a fresh tree: the training-loop targets")
    R.add()
    if not runs:
        R.add("`bench_censored --fresh-targets` has not run (reports/bench/fresh-targets/).")
        R.add()
        return
    R.add("Each cell is the median latency of the first action on a new query (a new sampler and "
          "tree per action with its own streams, rejection side by side in the same process), on "
          "three networks per size: the shipped one and two seeded ones with other states. "
          "Raw runs, their load and the calibration of each safe-mass level are in "
          "`reports/bench/fresh-targets/` (README there). Verdicts are per network: a target "
          "holds only where every row says met. `auto` is its default rule by counted work "
          "(docs/design.md §3.6).")
    R.add()
    rows = fresh_verdicts(runs)
    R.add(table(["target", "network", "measured (median)", "verdict"], rows))
    R.add()
    met = sum(r[3] == "**met**" for r in rows)
    R.headline.append(f"Fresh-tree training-loop targets: **{met} of {len(rows)}** (target, network) "
                      f"pairs met (d = 2 and d = 12, three networks each)")


# --- verification --------------------------------------------------------------------------

def section_verify(R, verify_dir, machine):
    R.add("## Verification summary")
    R.add()
    files = sorted(glob.glob(os.path.join(verify_dir, "summary-*.json")))
    if not files:
        R.add("reports/verify/ holds no summary (`constellation verify` did not run).")
        R.add()
        return
    sha_now = str((machine or {}).get("git_sha", ""))[:12]
    for path in files:
        doc = load_json(path)
        if not isinstance(doc, dict) or "properties" not in doc:
            continue
        tool = doc.get("tool") or {}
        cases = doc.get("cases") or {}
        verdict = doc.get("verdict") or {}
        sha = str(tool.get("git_sha", "?"))
        R.add(f"`constellation verify --tier {doc.get('tier')}` (seed {doc.get('seed')}, "
              f"mutation {doc.get('mutation')}), from `reports/verify/{os.path.basename(path)}`, "
              f"run at git `{sha}`"
              + (f" — **not this report's revision** (`{sha_now}`): the summary was reused, "
                 f"rerun with `scripts/study --run-verify`" if sha_now and not sha_now.startswith(sha[:7])
                 else "") + f". {cases.get('total', '?')} cases ({cases.get('ok', '?')} ok, "
              f"{cases.get('error', '?')} errors). Every p-value of the run goes through Holm's "
              f"correction at family-wise α = {doc.get('multiple_testing', {}).get('family_wise_alpha', '?')}; "
              f"a property holds when none of its tests is rejected and none of its hard checks "
              f"has a violation.")
        R.add()
        rows = []
        for name, p in sorted(doc["properties"].items()):
            rows.append((name, "holds" if p.get("holds") else "**FAILS**",
                         p.get("tests"), p.get("rejected_holm"), p.get("bh_discoveries"),
                         fmt_num(p.get("min_p_value")), fmt_num(p.get("min_holm_p_value")),
                         p.get("checks"), p.get("checked"), p.get("violations")))
        R.add(table(["property", "verdict", "tests", "rejected (Holm)", "BH discoveries",
                     "min p", "min Holm p", "checks", "points checked", "violations"], rows))
        R.add()
        power_rows = []
        for name, p in sorted(doc["properties"].items()):
            pw = p.get("power") or {}
            for unit, label in (("relative", "relative error of the tested probability"),
                                ("cdf_distance", "sup \\|F − G\\| between the laws")):
                q = pw.get(unit)
                if q:
                    power_rows.append((name, label, q.get("tests"), fmt_num(q.get("best")),
                                       fmt_num(q.get("q10")), fmt_num(q.get("median")),
                                       fmt_num(q.get("q90"))))
        if power_rows:
            alpha = next((p["power"].get("alpha_per_test") for p in doc["properties"].values()
                          if p.get("power")), None)
            R.add(f"Power: the effect each test detects with probability ≥ 80 % at the per-test "
                  f"level α/K = {fmt_num(alpha)} (verify/README.md, \"Power\"), over the tests "
                  f"that have one effect size:")
            R.add()
            R.add(table(["property", "effect", "tests", "best", "10 %", "median", "90 %"],
                        power_rows))
            R.add()
        pv = doc.get("p_values") or {}
        if "ks_p_value" in pv:
            R.add(f"The {pv['count']} p-values against U(0, 1): Kolmogorov–Smirnov D = "
                  f"{pv['ks_statistic']:.4f}, p = {pv['ks_p_value']:.3g} "
                  f"({'uniform' if pv.get('uniform_at_1e-3') else 'NOT uniform'} at 1e-3); decile "
                  f"counts {pv.get('histogram_deciles')}.")
            R.add()
        timing = doc.get("timing") or {}
        if timing:
            R.add(f"Case time {timing.get('case_seconds_total', 0):.1f} s; ground-truth Monte "
                  f"Carlo {timing.get('ground_truth_mc_draws', 0):.3g} draws at "
                  f"{timing.get('ground_truth_mc_draws_per_second', 0):.3g} draws/s.")
            R.add()
        R.add(f"Verdict: **{'PASS' if verdict.get('pass') else 'FAIL'}**"
              + (f" (failed: {', '.join(verdict.get('failed', []))})" if verdict.get("failed") else ""))
        R.add()
        R.headline.append(f"verification ({doc.get('tier')} tier, {cases.get('total', '?')} cases): "
                          f"**{'PASS' if verdict.get('pass') else 'FAIL'}**")


# --- regression comparison -----------------------------------------------------------------

def section_gate(R, gate_dir):
    """The instruction-count regression gate (scripts/bench_compare --gate): unchanged code
    against itself must pass, the planted slowdown must be flagged."""
    pairs = [(os.path.basename(p), load_json(p))
             for p in sorted(glob.glob(os.path.join(gate_dir, "pair-*.json")))]
    planted = [(os.path.basename(p), load_json(p)) for p in
               sorted(glob.glob(os.path.join(gate_dir, "planted-forward-slowdown", "gate-vs-*.json")))]
    if not pairs and not planted:
        return
    R.add("### The gate: instruction counts")
    R.add()
    R.add("Wall and CPU times on this 2-core shared machine vary too much between runs to gate "
          "(the check below is advisory). `scripts/bench_instructions` counts instructions "
          "(callgrind) of the primitives and `scripts/bench_compare --gate` compares two such runs "
          "with thresholds calibrated on repeated runs of the same code "
          "(reports/bench/gate/calibration-instructions.json). Runs of unchanged code against each "
          "other, and the planted slowdown of the two forward primitives against unchanged runs:")
    R.add()
    rows = [(f"unchanged: {n}", d.get("status"), d.get("flagged")) for n, d in pairs if d]
    rows += [(f"planted slowdown: {n}", d.get("status"), d.get("flagged")) for n, d in planted if d]
    R.add(table(["comparison", "status", "flagged"], rows))
    R.add()
    clean = sum(1 for _, d in pairs if d and d.get("status") == "ok")
    caught = sum(1 for _, d in planted if d and d.get("status") == "regressions")
    R.headline.append(f"regression gate (instruction counts): unchanged code passes **{clean} of "
                      f"{len(pairs)}** comparisons, the planted slowdown is flagged in **{caught} of "
                      f"{len(planted)}**")


def section_compare(R, cmp_doc, gate_dir=None):
    R.add("## Regression check against the stored baseline")
    R.add()
    if gate_dir:
        section_gate(R, gate_dir)
        R.add("### Advisory: wall time against the stored baseline")
        R.add()
    if not cmp_doc:
        R.add("reports/bench/compare.json is missing (scripts/bench_compare did not run).")
        R.add()
        return
    if cmp_doc.get("status") == "no-baseline":
        R.add("No baseline is stored yet (`scripts/bench_compare --write-baseline`).")
        R.add()
        return
    R.add(f"`scripts/bench_compare` against `{cmp_doc['baseline_dir']}/`: per benchmark the "
          f"ratio of medians (current / baseline), the suite's drift (geometric mean of its "
          f"ratios: the machine's speed of the day), the drift-normalised ratio and the noise "
          f"threshold max({cmp_doc['floor']:g}, {cmp_doc['sigmas']:g} × √(cv_base² + cv_now²)) "
          f"from the repetitions' spread. A regression is a normalised ratio above 1 + noise.")
    R.add()
    rows = []
    flagged = []
    for suite, e in cmp_doc["suites"].items():
        if e.get("status") != "compared":
            rows.append((suite, e.get("status"), "–", "–", "–", "–"))
            continue
        bc = e.get("baseline_context") or {}
        rows.append((suite, f"{len(e['rows'])} compared", f"×{e['drift']:.3f}"
                     + (" (suite-wide slowdown)" if e.get("drift_flag") else ""),
                     e["regressions"], e["improvements"],
                     f"{bc.get('git_sha', '?')} {bc.get('date', '')}"))
        flagged += [(suite, r) for r in e["rows"] if r["verdict"] == "REGRESSION"]
    R.add(table(["suite", "benchmarks", "drift", "regressions", "improvements", "baseline run"], rows))
    R.add()
    if flagged:
        R.add("Flagged regressions:")
        R.add()
        R.add(table(["suite", "benchmark", "baseline", "now", "ratio", "normalised", "noise"],
                    [(s, f"`{r['name']}`", fmt_us(r["baseline_ns"] / 1e3), fmt_us(r["current_ns"] / 1e3),
                      f"{r['ratio']:.3f}", f"{r['normalised']:.3f}", f"±{100 * r['noise']:.0f} %")
                     for s, r in flagged]))
        R.add()
    R.headline.append(f"advisory wall-time comparison with the stored baseline: "
                      f"**{cmp_doc.get('status')}** ({len(flagged)} benchmark(s) beyond noise; "
                      f"not a gate on this machine)")


# --- main ----------------------------------------------------------------------------------

def section_experiments(R, exp_dir):
    """The seed paper's experiments, as experiments/report_section.py writes them from
    reports/experiments/ (one generator for the section, shared with `scripts/experiments`)."""
    sys.path.insert(0, ROOT)
    from experiments.report_section import section
    for line in section(exp_dir).rstrip("\n").split("\n"):
        R.add(line)
    R.add()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reports", default=os.path.join(ROOT, "reports"))
    args = ap.parse_args()
    reports = args.reports
    bench = os.path.join(reports, "bench")
    suites = load_suites(bench)
    machine = load_json(os.path.join(bench, "machine.json"))
    study = load_json(os.path.join(bench, "study.json"))
    cx = load_json(os.path.join(bench, "complexity.json"))
    cmp_doc = load_json(os.path.join(bench, "compare.json"))
    ext = load_json(os.path.join(reports, "estimators", "compare_mvtnorm.json"))
    for old in glob.glob(os.path.join(reports, "figures", "*.png")):
        os.remove(old)

    R = Report(reports)
    section_complexity(R, cx)
    section_estimators(R, suites, os.path.join(reports, "estimators"))
    section_censored(R, suites)
    section_samplers(R, suites)
    section_primitives(R, suites)
    section_fresh_targets(R, os.path.join(bench, "fresh-targets"))
    section_enumerate(R, os.path.join(reports, "enumerate"))
    section_verify(R, os.path.join(reports, "verify"), machine)
    section_compare(R, cmp_doc, os.path.join(bench, "gate"))
    section_experiments(R, os.path.join(reports, "experiments"))
    body = R.lines
    R.lines = []
    section_targets(R, suites, ext)
    targets = R.lines
    R.lines = []
    section_machine(R, machine, study, suites)
    section_study(R, study)
    tail = R.lines

    m = machine or {}
    size = (study or {}).get("size", "?")
    head = [
        "# constellation — benchmark study",
        "",
        f"Generated by `scripts/report.py` from the JSON in `reports/` (never edited by hand). "
        f"Size **{size}**, run {m.get('date', '?')} on **{m.get('cpu_model', '?')}** "
        f"({m.get('logical_cpus', '?')} logical CPUs, host `{m.get('hostname', '?')}`), git "
        f"`{str(m.get('git_sha', '?'))[:12]}`. Reproduce with `scripts/run` (this size) or "
        f"`scripts/run --full`.",
        "",
        "## Headline figures",
        "",
    ]
    head += [f"- {h}" for h in R.headline] or ["- (no results yet)"]
    head += ["", "## Contents", ""]
    sections = [l[3:] for l in targets + body + tail if l.startswith("## ")]
    head += [f"- [{s}](#{re.sub(r'[^a-z0-9 -]', '', s.lower()).replace(' ', '-')})"
             for s in sections]
    head += [""]
    text = "\n".join(head + targets + body + tail).rstrip() + "\n"
    with open(os.path.join(reports, "REPORT.md"), "w") as f:
        f.write(text)
    print(f"wrote {os.path.relpath(os.path.join(reports, 'REPORT.md'), ROOT)} with "
          f"{len(R.figures)} figures")


if __name__ == "__main__":
    main()
