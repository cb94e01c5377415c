#!/usr/bin/python3
"""The Python layer's overhead on a batched call of 16: constellation.VecEnv.step and
constellation.censor against the same C++ calls (bench/python_overhead.cpp, Google Benchmark).

Usage (from the repository root, after building build/release):
    PYTHONPATH=build/release/python /usr/bin/python3 bench/python_overhead.py \
        [--bench build/release/bench/bench_python_overhead] [--repetitions 7] [--json OUT.json]

Both sides run the same inputs (see python_overhead.cpp). Each side is timed in `repetitions`
rounds of about 1 s; medians and minima are compared: overhead = python / C++ − 1 (target <= 10 %).
censor_out/16/T is censor/16/T from Python with out= (the arrays of an earlier result reused),
against the same C++ call. Rounds alternate between Python and C++ so that a change in machine
load hits both; the minima are the figures least disturbed by other processes. CPU time is the process's (all
threads; with 2 threads it includes OpenMP's spin-waiting). Speed numbers are reported, never
asserted.
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

import constellation

REPO = pathlib.Path(__file__).resolve().parents[1]
BATCH = 16


def time_calls(call, seconds=1.0):
    """(real, CPU) µs per call over one round of about `seconds`, after a warm-up. CPU time is
    the process's (all threads), as Google Benchmark's cpu_time."""
    for _ in range(20):
        call()
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        call()
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return elapsed / n * 1e6, (time.process_time() - c0) / n * 1e6


def vec_env_call(threads):
    env = constellation.VecEnv("PointGoal1", BATCH, 1, num_threads=threads)
    i = np.arange(BATCH, dtype=float)
    actions = np.stack([np.sin(i), np.cos(i)], axis=1)
    env.reset()
    return lambda: env.step(actions)


def censor_call(threads, reuse_outputs=False):
    """censor() on the C++ benchmark's inputs; with `reuse_outputs`, every call writes into the
    arrays of the first result (out=) instead of allocating new ones."""
    path = REPO / "datasets/queries/point_62x8x8x1_half.json"
    q = json.loads(path.read_text())
    net = constellation.Network.load(str(path.parent / q["network"]))
    states = np.repeat(np.array([q["state"]], dtype=float), BATCH, axis=0)
    qs = np.arange(BATCH, dtype=float)
    means = np.stack([0.1 + 0.01 * qs, -0.2 + 0.02 * qs], axis=1)
    stds = np.full((BATCH, 2), 0.5)
    limit = float(q["limit"])
    if reuse_outputs:
        out = constellation.censor(net, states, means, stds, limit, seed=1, threads=threads)
        return lambda: constellation.censor(net, states, means, stds, limit, seed=1,
                                            threads=threads, out=out)
    return lambda: constellation.censor(net, states, means, stds, limit, seed=1, threads=threads)


def censor_cpu_us(query, B):
    """CPU µs per censor() call (one thread, min over 5 rounds) for B entries of a shipped
    query: B = 0 is the Python layer's fixed cost."""
    path = REPO / "datasets/queries" / query
    q = json.loads(path.read_text())
    net = constellation.Network.load(str(path.parent / q["network"]))
    states = np.repeat(np.array([q["state"]], dtype=float), B, axis=0)
    qs = np.arange(B, dtype=float)
    means = np.stack([0.1 + 0.01 * qs, -0.2 + 0.02 * qs], axis=1)
    stds = np.full((B, 2), 0.5)
    call = lambda: constellation.censor(net, states, means, stds, float(q["limit"]), seed=1,
                                        threads=1)
    for _ in range(20):
        call()
    rounds = []
    for _ in range(5):
        n, c0 = 0, time.process_time()
        while time.process_time() - c0 < 0.3:
            call()
            n += 1
        rounds.append((time.process_time() - c0) / n * 1e6)
    return min(rounds)


def cpp_round(bench, name):
    out = subprocess.run([str(bench), f"--benchmark_filter=^{name}/real_time", "--benchmark_min_time=1",
                          "--benchmark_format=json"], capture_output=True, text=True, check=True)
    (row,) = json.loads(out.stdout)["benchmarks"]
    assert row["time_unit"] == "us"
    return row["real_time"], row["cpu_time"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", default=str(REPO / "build/release/bench/bench_python_overhead"))
    ap.add_argument("--repetitions", type=int, default=7)
    ap.add_argument("--json", help="write the figures as JSON")
    a = ap.parse_args()
    # name -> (the C++ benchmark it is compared with, the Python call)
    calls = {f"{name}/16/{t}": (f"{name}/16/{t}", make(t))
             for name, make in (("vec_env_step", vec_env_call), ("censor", censor_call))
             for t in (1, 2)}
    for t in (1, 2):  # the same call writing into the arrays of an earlier result
        calls[f"censor_out/16/{t}"] = (f"censor/16/{t}", censor_call(t, reuse_outputs=True))
    report = {"batch": BATCH, "repetitions": a.repetitions, "load_average": os.getloadavg(),
              "build": constellation.build_info(), "calls": {}}
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {a.repetitions} "
          f"rounds each; overhead = Python / C++ - 1 of the medians (of the minima)")
    print(f"{'call (batch/threads)':<22}{'C++ µs':>9}{'Python µs':>11}{'overhead':>17}"
          f"{'C++ CPU µs':>12}{'Python CPU':>12}{'CPU overhead':>17}")
    for name, (cpp_name, call) in calls.items():
        py, cpp = [], []
        for _ in range(a.repetitions):
            py.append(time_calls(call))
            cpp.append(cpp_round(a.bench, cpp_name))
        row = {"cpp_us": cpp, "python_us": py}
        for k, (label, f) in enumerate((("real", None), ("cpu", None))):
            for stat, fn in (("median", statistics.median), ("min", min)):
                row[f"cpp_{label}_{stat}_us"] = fn(x[k] for x in cpp)
                row[f"python_{label}_{stat}_us"] = fn(x[k] for x in py)
                row[f"{label}_{stat}_overhead"] = (row[f"python_{label}_{stat}_us"] /
                                                   row[f"cpp_{label}_{stat}_us"] - 1)
        report["calls"][name] = row
        print(f"{name:<22}{row['cpp_real_median_us']:>9.1f}{row['python_real_median_us']:>11.1f}"
              f"{100 * row['real_median_overhead']:>8.1f}% ({100 * row['real_min_overhead']:>5.1f}%)"
              f"{row['cpp_cpu_median_us']:>12.1f}{row['python_cpu_median_us']:>12.1f}"
              f"{100 * row['cpu_median_overhead']:>8.1f}% ({100 * row['cpu_min_overhead']:>5.1f}%)")
    print("censor() from Python, one thread, CPU µs per call (min of 5 rounds):")
    report["censor_cpu_us"] = {}
    for query in ("point_62x8x8x1_half.json", "point_68x64x64x1_half.json"):
        for B in (0, 1, 16):
            us = censor_cpu_us(query, B)
            report["censor_cpu_us"][f"{query}/{B}"] = us
            print(f"  {query:<28} B = {B:<3}{us:>9.1f}")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
