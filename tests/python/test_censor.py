"""constellation.censor: equals `constellation sample` on shipped queries, shapes and dtypes,
thread-count independence, the safe-mass interval against Monte Carlo, and bad input."""
import math

import numpy as np
import pytest

import constellation
from conftest import QUERIES, load_query, run_cli


def as_float(x):
    return float(x)  # json_number writes non-finite numbers as "inf", "-inf", "nan"


@pytest.mark.parametrize("query,mode", [
    ("point_62x8x8x1_half.json", "walk"),
    ("point_62x8x8x1_1e-2.json", "walk"),
    ("point_62x8x8x1_half.json", "exact"),
    ("point_62x8x8x1_half.json", "rejection"),
    ("point_62x8x8x1_linear.json", "linear"),
    ("small_2x6x1_correlated.json", "walk"),
    ("small_3x6x1.json", "walk"),
    ("small_1x5x1.json", "exact"),
])
def test_equals_the_cli_sample_command(cli, query, mode):
    count, seed = 6, 12345
    code, out, err = run_cli(cli, "sample", QUERIES / query, "--mode", mode, "--count", count,
                             "--seed", seed)
    assert code == 0, err
    r = constellation.censor(**load_query(query), mode=mode, seed=seed, count=count)
    samples = out["samples"]
    assert len(samples) == count
    for i, s in enumerate(samples):
        assert s["outcome"] == "action"
        # Bit for bit: JSON carries doubles with round-trip precision.
        assert r["actions"][0, i].tolist() == s["action"]
        assert r["cost"][0, i] == s["cost"]
        assert r["log_density"][0, i] == as_float(s["log_density"])
        assert r["source_names"][r["source"][0, i]] == s["source"]
        assert bool(r["unsafe"][0, i]) == (not s["safe"])
    stats = out["stats"]
    assert r["mode"] == stats["mode"] == mode
    if "safe_mass" in stats:
        assert r["safe_mass_lower"][0] == stats["safe_mass"]["lower"]
        assert r["safe_mass_upper"][0] == stats["safe_mass"]["upper"]
    else:
        assert math.isnan(r["safe_mass_lower"][0]) and math.isnan(r["safe_mass_upper"][0])


def test_default_mode_is_the_batch_api_default(cli):
    q = load_query("small_2x4x1.json")
    a = constellation.censor(**q, seed=3, count=4)
    b = constellation.censor(**q, seed=3, count=4, mode=constellation.default_mode())
    assert a["mode"] == constellation.default_mode()
    np.testing.assert_array_equal(a["actions"], b["actions"])
    # The batch API's default is auto (reproducible from the seed with its default k); the CLI
    # with --mode auto draws the same actions.
    assert constellation.default_mode() == "auto"
    code, out, err = run_cli(cli, "sample", QUERIES / "small_2x4x1.json", "--count", 4,
                             "--seed", 3, "--mode", "auto")
    assert code == 0, err
    assert a["actions"][0].tolist() == [s["action"] for s in out["samples"]]


def batch_of_states(B, seed):
    q = load_query("point_62x8x8x1_half.json")
    rng = np.random.default_rng(seed)
    q["states"] = rng.normal(size=(B, 60))
    q["means"] = rng.normal(scale=0.3, size=(B, 2))
    q["stds_or_covariances"] = np.full((B, 2), 0.5)
    # Per-state limits a little above the cost at the mean: every state has safe actions.
    q["limit"] = q["network"](np.hstack([q["states"], q["means"]]))[:, 0] + 0.3
    return q


def test_shapes_and_dtypes():
    B = 16
    q = batch_of_states(B, seed=1)
    # walk: every state gets a tree, so the safe-mass interval is defined (auto, the default,
    # builds no tree when its rejection stage serves, and reports NaN there).
    r = constellation.censor(**q, seed=9, mode="walk")
    assert r["actions"].shape == (B, 2) and r["actions"].dtype == np.float64
    for key in ("cost", "log_density", "microseconds"):
        assert r[key].shape == (B,) and r[key].dtype == np.float64, key
    assert r["source"].dtype == np.int8 and r["outcome"].dtype == np.int8
    assert r["unsafe"].dtype == np.bool_ and r["no_safe_action"].dtype == np.bool_
    for key in ("safe_mass_lower", "safe_mass_upper", "query_microseconds"):
        assert r[key].shape == (B,)
    assert (r["outcome"] == 0).all() and not r["no_safe_action"].any()
    assert (r["microseconds"] >= 0).all() and (r["query_microseconds"] > 0).all()
    # Every action is safe under the network (walk is exact in its safety).
    net = q["network"]
    f = net(np.hstack([q["states"], r["actions"]]))[:, 0]
    np.testing.assert_allclose(f, r["cost"], rtol=0, atol=1e-12)
    assert (f <= q["limit"]).all() and not r["unsafe"].any()
    assert (r["safe_mass_upper"] > 0).all()  # lazily built: lower may still be 0
    assert (r["safe_mass_lower"] <= r["safe_mass_upper"]).all()
    r3 = constellation.censor(**q, seed=9, count=3, mode="walk")
    assert r3["actions"].shape == (B, 3, 2) and r3["cost"].shape == (B, 3)
    np.testing.assert_array_equal(r3["actions"][:, 0], r["actions"])


def test_batch_results_do_not_depend_on_the_thread_count():
    q = batch_of_states(24, seed=2)
    r1 = constellation.censor(**q, seed=5, count=2, threads=1)
    r2 = constellation.censor(**q, seed=5, count=2, threads=2)
    for key in ("actions", "cost", "log_density", "safe_mass_lower", "safe_mass_upper"):
        np.testing.assert_array_equal(r1[key], r2[key])
    # Entry q's streams are keyed by q: entry 0 alone equals entry 0 of the batch.
    first = {k: (v[:1] if isinstance(v, np.ndarray) and v.ndim else v) for k, v in q.items()}
    r0 = constellation.censor(**first, seed=5, count=2)
    np.testing.assert_array_equal(r0["actions"][0], r1["actions"][0])


def test_per_state_limits_boxes_and_covariances():
    q = batch_of_states(4, seed=3)
    B = 4
    cov = np.stack([np.array([[0.25, 0.1], [0.1, 0.3]])] * B)
    lower = q["means"] - 1.0
    upper = q["means"] + 1.0
    limits = q["limit"] + np.array([0.0, 0.1, 0.2, 0.3])
    r = constellation.censor(q["network"], q["states"], q["means"], cov, limits, lower=lower,
                             upper=upper, seed=1)
    assert ((r["actions"] >= lower) & (r["actions"] <= upper)).all()
    assert (r["cost"] <= limits).all()


def test_safe_mass_interval_against_monte_carlo():
    # Independent ground truth: the fraction of 200 000 draws of N on the root box (by numpy)
    # whose cost (Network.evaluate, itself checked against torch) is <= C.
    q = load_query("point_62x8x8x1_half.json")
    r = constellation.censor(**q, mode="exact", seed=1)
    lo, hi = r["safe_mass_lower"][0], r["safe_mass_upper"][0]
    assert hi - lo < 1e-9  # resolved
    mean, std = q["means"][0], q["stds_or_covariances"][0]
    rng = np.random.default_rng(11)
    n = 200_000
    x = rng.normal(mean, std, size=(4 * n, 2))
    x = x[(np.abs(x - mean) <= 3.5 * std).all(axis=1)][:n]
    cost = q["network"](np.hstack([np.repeat(q["states"], n, axis=0), x]))[:, 0]
    p = (cost <= q["limit"]).mean()
    assert abs(p - lo) < 5 * math.sqrt(p * (1 - p) / n)


def test_no_safe_action_is_flagged():
    r = constellation.censor(**load_query("no_safe_action.json"), seed=1, count=3)
    assert r["no_safe_action"].tolist() == [True]
    assert r["outcome_names"][r["outcome"][0, 0]] == "no-safe-action"
    assert np.isnan(r["actions"]).all() and (r["source"] == -1).all()
    assert r["safe_mass_upper"][0] == 0.0


def test_time_limit_and_budget_outcomes():
    q = load_query("point_68x64x64x1_1e-2.json")
    r = constellation.censor(**q, mode="exact", node_budget=3, seed=1)
    assert r["outcome_names"][r["outcome"][0]] == "budget"
    assert np.isnan(r["actions"][0]).all()


def test_bad_input_raises_value_error():
    q = batch_of_states(3, seed=4)
    net, s, m, sd = q["network"], q["states"], q["means"], q["stds_or_covariances"]
    with pytest.raises(ValueError, match=r"means: expected a 2-D array of shape \(B, d\)"):
        constellation.censor(net, s, m[0], sd, 1.0)
    with pytest.raises(ValueError, match=r"stds_or_covariances: expected shape \(B=3, d=2\) or"):
        constellation.censor(net, s, m, sd[:2], 1.0)
    with pytest.raises(ValueError, match=r"states: .* must have shape \(B=3, 60\)"):
        constellation.censor(net, s[:, :50], m, sd, 1.0)
    bad = m.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"means\[2, 1\] is nan"):
        constellation.censor(net, s, bad, sd, 1.0)
    with pytest.raises(ValueError, match=r"limit\[1\] is inf"):
        constellation.censor(net, s, m, sd, np.array([1.0, np.inf, 1.0]))
    with pytest.raises(ValueError, match="batch entry 1: .*std"):
        constellation.censor(net, s, m, np.array([[0.5, 0.5], [0.5, -0.1], [0.5, 0.5]]), 1.0)
    with pytest.raises(ValueError, match="count: must be at least 1"):
        constellation.censor(net, s, m, sd, 1.0, count=0)
    with pytest.raises(ValueError, match="count: must be at least 1"):
        constellation.censor(net, s, m, sd, 1.0, count=-2)
    with pytest.raises(ValueError, match=r"unknown sampling mode 'fast'.*known: walk, exact"):
        constellation.censor(net, s, m, sd, 1.0, mode="fast")
    with pytest.raises(ValueError, match=r"unknown mass estimator 'gnez'.*genz"):
        constellation.censor(net, s, m, sd, 1.0, estimator="gnez")
    with pytest.raises(ValueError, match=r"seed: must be an integer in \[0, 2\^64\)"):
        constellation.censor(net, s, m, sd, 1.0, seed=-1)
    with pytest.raises(ValueError, match="time_limit_ms"):
        constellation.censor(net, s, m, sd, 1.0, time_limit_ms=-1.0)
    with pytest.raises(ValueError, match="lower/upper: give both"):
        constellation.censor(net, s, m, sd, 1.0, lower=m - 1)
    with pytest.raises(ValueError, match="unknown keyword argument 'modes'"):
        constellation.censor(net, s, m, sd, 1.0, modes="walk")
    with pytest.raises(ValueError, match="batch entry 0: .*covariance"):
        cov = np.stack([np.array([[1.0, 2.0], [2.0, 1.0]])] * 3)  # indefinite
        constellation.censor(net, s, m, cov, 1.0)
    with pytest.raises(ValueError, match="batch entry 0: .*lower"):
        constellation.censor(net, s, m, sd, 1.0, lower=m[0] + 1, upper=m[0])


def test_out_writes_into_the_given_arrays():
    B = 8
    q = batch_of_states(B, seed=6)
    for extra in ({}, {"count": 3}):
        fresh = constellation.censor(**q, seed=4, mode="walk", **extra)
        out = constellation.censor(**q, seed=99, mode="walk", **extra)  # other numbers first
        arrays = {k: v for k, v in out.items() if isinstance(v, np.ndarray)}
        r = constellation.censor(**q, seed=4, mode="walk", out=out, **extra)
        assert r is out and set(r) == set(fresh)
        for key, value in fresh.items():
            if isinstance(value, np.ndarray):
                assert r[key] is arrays[key], key  # written in place, no new array
                if key not in ("microseconds", "query_microseconds"):  # wall times
                    np.testing.assert_array_equal(r[key], value, err_msg=key)
            else:
                assert r[key] == value, key
    # Entries without an action are reset, not left from the previous call.
    nsa = load_query("no_safe_action.json")
    out = constellation.censor(**dict(nsa, limit=1e9), seed=1)
    assert not np.isnan(out["actions"]).any()
    constellation.censor(**nsa, seed=1, out=out)
    assert np.isnan(out["actions"]).all() and (out["source"] == -1).all()
    assert out["no_safe_action"].tolist() == [True]


def test_out_may_be_an_input():
    # means given as the previous result's actions, written into that same array: the inputs
    # are read before any output is written.
    q = batch_of_states(6, seed=7)
    r = constellation.censor(**q, seed=1)
    means = r["actions"].copy()
    expected = constellation.censor(**dict(q, means=means), seed=2)
    got = constellation.censor(**dict(q, means=r["actions"]), seed=2, out=r)
    np.testing.assert_array_equal(got["actions"], expected["actions"])
    np.testing.assert_array_equal(got["cost"], expected["cost"])


def test_out_bad_input():
    q = batch_of_states(4, seed=8)
    r = constellation.censor(**q, seed=1)
    with pytest.raises(ValueError, match="out: expected a dict"):
        constellation.censor(**q, seed=1, out=[1, 2])
    with pytest.raises(ValueError, match="out: has no entry 'cost'"):
        constellation.censor(**q, seed=1, out={k: v for k, v in r.items() if k != "cost"})
    with pytest.raises(ValueError, match=r"out\['cost'\]: not an array of this dtype.*float64"):
        constellation.censor(**q, seed=1, out=dict(r, cost=r["cost"].astype(np.float32)))
    with pytest.raises(ValueError, match=r"out\['actions'\]: shape \(4, 3, 2\).*\(4, 2\)"):
        constellation.censor(**q, seed=1, out=constellation.censor(**q, seed=1, count=3))
    with pytest.raises(ValueError, match=r"out\['unsafe'\]: not C-contiguous"):
        constellation.censor(**q, seed=1, out=dict(r, unsafe=np.zeros(8, dtype=bool)[::2]))
    frozen = dict(r, source=r["source"].copy())
    frozen["source"].flags.writeable = False
    with pytest.raises(ValueError, match=r"out\['source'\]: not C-contiguous, aligned and writeable"):
        constellation.censor(**q, seed=1, out=frozen)
    smaller = batch_of_states(3, seed=8)
    with pytest.raises(ValueError, match=r"out\['actions'\]: shape \(4, 2\).*\(3, 2\)"):
        constellation.censor(**smaller, seed=1, out=r)


def test_arguments_by_position_and_by_name():
    q = batch_of_states(3, seed=9)
    net, s, m, sd, c = (q[k] for k in ("network", "states", "means", "stds_or_covariances",
                                        "limit"))
    a = constellation.censor(net, s, m, sd, c, seed=2)
    b = constellation.censor(limit=c, stds_or_covariances=sd, means=m, states=s, network=net,
                             seed=2)
    np.testing.assert_array_equal(a["actions"], b["actions"])
    with pytest.raises(TypeError, match="missing required argument 'stds_or_covariances'"):
        constellation.censor(net, s, m)
    with pytest.raises(TypeError, match="takes 5 positional arguments but 6 were given"):
        constellation.censor(net, s, m, sd, c, m - 1)  # lower is keyword-only
    with pytest.raises(TypeError, match="multiple values for 'means'"):
        constellation.censor(net, s, m, sd, c, means=m)
    with pytest.raises(TypeError, match="network: expected a constellation.Network"):
        constellation.censor("net", s, m, sd, c)
    with pytest.raises(ValueError, match="network is None"):
        constellation.censor(None, s, m, sd, c)
