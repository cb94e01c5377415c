"""constellation.prob: equals `constellation prob` on the shipped CDF cases, agrees with SciPy
on boxes, and rejects bad input."""
import json

import numpy as np
import pytest
import scipy.stats

import constellation
from conftest import CDF_CASES, run_cli


def case_kwargs(case):
    kw = {}
    d = len(case["mean"])
    for key in ("lower", "upper"):
        if key in case:
            inf = -np.inf if key == "lower" else np.inf
            kw[key] = np.array([inf if v is None else v for v in case[key]], dtype=float)
    if "A" in case:
        kw["A"] = np.array(case["A"], dtype=float).reshape(-1, d)
        kw["b"] = np.array(case["b"], dtype=float)
    return kw


@pytest.mark.parametrize("name,estimator", [
    ("B1", None), ("B1", "genz"), ("B1", "tilting"), ("B1", "mc"),
    ("P1", None), ("P4", None), ("B2", None), ("B8_d2", "exact-2d"),
])
def test_equals_the_cli_prob_command(cli, name, estimator):
    path = CDF_CASES / f"{name}.json"
    case = json.loads(path.read_text())
    args = ["prob", path, "--seed", 7] + (["--estimator", estimator] if estimator else [])
    code, out, err = run_cli(cli, *args)
    assert code == 0, err
    r = constellation.prob(np.array(case["mean"], dtype=float),
                           np.array(case["covariance"], dtype=float), estimator=estimator,
                           seed=7, **case_kwargs(case))
    assert r["estimator"] == out["estimator"]
    for key in ("probability", "log_probability", "error", "samples", "iterations"):
        assert r[key] == out[key], key
    assert r["status"] == out["status"] and r["error_kind"] == out["error_kind"]


def test_box_masses_against_scipy():
    cov = np.array([[1.0, 0.5], [0.5, 2.0]])
    mean = np.array([0.2, -0.1])
    upper = np.array([0.7, 1.3])
    r = constellation.prob(mean, cov, upper=upper)
    ref = scipy.stats.multivariate_normal(mean, cov).cdf(upper)
    assert r["estimator"] == "exact-2d"
    assert abs(r["probability"] - ref) < 1e-7
    r1 = constellation.prob(np.array([0.0]), np.array([[4.0]]), lower=np.array([-1.0]),
                            upper=np.array([3.0]))
    ref1 = scipy.stats.norm.cdf(1.5) - scipy.stats.norm.cdf(-0.5)
    assert r1["estimator"] == "exact-1d" and abs(r1["probability"] - ref1) < 1e-14


def test_bad_input_raises_value_error():
    m, S = np.zeros(2), np.eye(2)
    with pytest.raises(ValueError, match=r"unknown.*'gnez'.*exact-1d"):
        constellation.prob(m, S, upper=np.ones(2), estimator="gnez")
    with pytest.raises(ValueError, match=r"covariance: expected a 2-D array of shape \(d=2, d=2\)"):
        constellation.prob(m, np.eye(3))
    with pytest.raises(ValueError, match="'A' is given without 'b'"):
        constellation.prob(m, S, A=np.ones((1, 2)))
    with pytest.raises(ValueError, match=r"lower\[1\] is nan"):
        constellation.prob(m, S, lower=np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="exact-1d"):  # wrong dimension for the estimator
        constellation.prob(m, S, upper=np.ones(2), estimator="exact-1d")
    with pytest.raises(ValueError, match="samples"):
        constellation.prob(m, S, upper=np.ones(2), estimator="mc", samples=-5)
