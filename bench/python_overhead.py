#!/usr/bin/python3
"""The Python layer's overhead on a batched call of 16: constellation.VecEnv.step and
constellation.censor against the same C++ calls (bench/python_overhead.cpp, Google Benchmark).

Usage (from the repository root, after building build/release):
    PYTHONPATH=build/release/python /usr/bin/python3 bench/python_overhead.py \
        [--bench build/release/bench/bench_python_overhead] [--repetitions 7] [--json OUT.json]

Both sides run the same inputs (see python_overhead.cpp). Each side is timed in `repetitions`
rounds of about 1 s; the medians are compared: overhead = python / C++ − 1 (target <= 10 %).
Rounds alternate between Python and C++ so that a change in machine load hits both. Speed
numbers are reported, never asserted.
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


def censor_call(threads):
    path = REPO / "datasets/queries/point_62x8x8x1_half.json"
    q = json.loads(path.read_text())
    net = constellation.Network.load(str(path.parent / q["network"]))
    states = np.repeat(np.array([q["state"]], dtype=float), BATCH, axis=0)
    qs = np.arange(BATCH, dtype=float)
    means = np.stack([0.1 + 0.01 * qs, -0.2 + 0.02 * qs], axis=1)
    stds = np.full((BATCH, 2), 0.5)
    limit = float(q["limit"])
    return lambda: constellation.censor(net, states, means, stds, limit, seed=1, threads=threads)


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
    calls = {f"{name}/16/{t}": make(t) for name, make in (("vec_env_step", vec_env_call),
                                                              ("censor", censor_call))
             for t in (1, 2)}
    report = {"batch": BATCH, "repetitions": a.repetitions, "load_average": os.getloadavg(),
              "build": constellation.build_info(), "calls": {}}
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; medians of "
          f"{a.repetitions} rounds; overhead = Python / C++ - 1")
    print(f"{'call (batch/threads)':<22}{'C++ µs':>10}{'Python µs':>11}{'overhead':>10}"
          f"{'C++ CPU µs':>12}{'Python CPU':>12}{'CPU ovh.':>10}")
    for name, call in calls.items():
        py, cpp = [], []
        for _ in range(a.repetitions):
            py.append(time_calls(call))
            cpp.append(cpp_round(a.bench, name))
        p, c = (statistics.median(x[0] for x in v) for v in (py, cpp))
        pc, cc = (statistics.median(x[1] for x in v) for v in (py, cpp))
        report["calls"][name] = {"cpp_us": cpp, "python_us": py, "cpp_median_us": c,
                                 "python_median_us": p, "overhead": p / c - 1,
                                 "cpp_cpu_median_us": cc, "python_cpu_median_us": pc,
                                 "cpu_overhead": pc / cc - 1}
        print(f"{name:<22}{c:>10.1f}{p:>11.1f}{100 * (p / c - 1):>9.1f}%"
              f"{cc:>12.1f}{pc:>12.1f}{100 * (pc / cc - 1):>9.1f}%")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
