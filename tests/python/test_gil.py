"""The GIL is released inside the batch calls: while one Python thread is inside a long C++
call, another Python thread keeps running. The main thread records time stamps while a worker
thread makes the call; if the call held the GIL, no stamp could fall in the middle half of the
call (the main thread can hold the GIL at most one switch interval, 5 ms, after the worker
asks for it, and every call here lasts over 20 ms). A loaded machine can starve the main
thread of CPU, so each call gets up to five attempts; a call that holds the GIL fails all five.
"""
import threading
import time

import numpy as np

import constellation
from conftest import load_query


def stamps_inside(call):
    stamps, window = [], {}

    def worker():
        window["t0"] = time.perf_counter()
        call()
        window["t1"] = time.perf_counter()

    th = threading.Thread(target=worker)
    th.start()
    while th.is_alive():
        stamps.append(time.perf_counter())
    th.join()
    t0, t1 = window["t0"], window["t1"]
    lo, hi = t0 + 0.25 * (t1 - t0), t1 - 0.25 * (t1 - t0)
    return sum(lo < s < hi for s in stamps), t1 - t0


def assert_releases_gil(call, min_seconds=0.04):
    results = []
    for _ in range(5):
        inside, seconds = stamps_inside(call)
        assert seconds > min_seconds, f"the call took {seconds:.3f} s: too short to judge"
        results.append(inside)
        if inside >= 10:
            return
    raise AssertionError(f"no Python progress during the call: stamps inside {results}")


def test_censor_releases_the_gil():
    q = load_query("point_68x64x64x1_1e-2.json")
    B = 8
    q = dict(q, states=np.repeat(q["states"], B, axis=0), means=np.repeat(q["means"], B, axis=0),
             stds_or_covariances=np.repeat(q["stds_or_covariances"], B, axis=0))
    assert_releases_gil(lambda: constellation.censor(**q, mode="exact", count=4, threads=1))


def test_vec_env_step_releases_the_gil():
    # 6 environments of 1000 physics steps each per call: > 20 ms on one thread.
    env = constellation.VecEnv("PointGoal1", 6, 1, frame_skip=1000, num_threads=1)
    env.reset()
    actions = np.zeros((6, 2))
    assert_releases_gil(lambda: env.step(actions), min_seconds=0.02)


def test_network_evaluate_releases_the_gil():
    rng = np.random.default_rng(0)
    net = constellation.Network([rng.normal(size=(256, 256))] * 4 + [rng.normal(size=(1, 256))],
                                [np.zeros(256)] * 4 + [np.zeros(1)])
    x = rng.normal(size=(20000, 256))
    assert_releases_gil(lambda: net(x))


def test_the_probe_sees_a_call_that_holds_the_gil():
    # Control: the regular-expression engine holds the GIL while it backtracks (about 1 s
    # here), so the probe sees no Python progress inside the call.
    import re

    inside, seconds = stamps_inside(lambda: re.match(r"(a*)*b", "a" * 23))
    assert seconds > 0.1 and inside == 0
