"""constellation.linear_layer: Dalal et al.'s projection against independent NumPy/SciPy
computations, and bad input."""
import numpy as np
import pytest
import scipy.optimize

import constellation


def test_one_constraint_equals_the_closed_form():
    rng = np.random.default_rng(1)
    B, d = 64, 3
    a = rng.normal(size=(B, d))
    g = rng.normal(size=(B, d))
    c = rng.normal(size=B)
    C = 0.2
    r = constellation.linear_layer(c, g, a, C)
    # Dalal et al. (2018) §4: λ* = max(0, (gᵀa + c − C) / gᵀg), a* = a − λ* g.
    lam = np.maximum(0.0, ((g * a).sum(1) + c - C) / (g * g).sum(1))
    np.testing.assert_allclose(r["actions"], a - lam[:, None] * g, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["multipliers"][:, 0], lam, rtol=0, atol=1e-12)
    assert r["actions"].shape == (B, d) and r["multipliers"].shape == (B, 1)
    assert r["projected"].dtype == np.bool_
    np.testing.assert_array_equal(r["projected"], lam > 0)
    assert (r["predicted_cost"][:, 0] <= C + 1e-12).all()
    assert r["projection"] == "largest-multiplier"
    assert (np.array(r["status_names"])[r["status"]] == "ok").all()


def test_qp_projection_against_scipy():
    rng = np.random.default_rng(2)
    B, k, d = 8, 3, 2
    a = rng.normal(size=(B, d)) * 2
    g = rng.normal(size=(B, k, d))
    c = rng.normal(size=(B, k))
    limit = np.full((B, k), 0.5)
    r = constellation.linear_layer(c, g, a, limit, projection="qp")
    for q in range(B):
        cons = [{"type": "ineq", "fun": (lambda x, i=i: limit[q, i] - c[q, i] - g[q, i] @ x)}
                for i in range(k)]
        ref = scipy.optimize.minimize(lambda x: 0.5 * np.sum((x - a[q]) ** 2), a[q],
                                      constraints=cons, method="SLSQP",
                                      options={"ftol": 1e-14, "maxiter": 500})
        if r["status_names"][r["status"][q]] == "ok":
            np.testing.assert_allclose(r["actions"][q], ref.x, atol=1e-6)


def test_limit_shapes_broadcast():
    a = np.zeros((2, 2))
    g = np.array([[1.0, 0.0], [0.0, 1.0]])
    c = np.array([1.0, 1.0])
    r = constellation.linear_layer(c, g, a, np.array([0.0, 0.5]))
    np.testing.assert_allclose(r["actions"], [[-1.0, 0.0], [0.0, -0.5]], atol=1e-15)


def test_bad_input_raises_value_error():
    a = np.zeros((2, 2))
    with pytest.raises(ValueError, match=r"g: expected a 2-D array of shape \(B=2, d=2\)"):
        constellation.linear_layer(np.zeros(2), np.zeros((2, 3)), a, 0.0)
    with pytest.raises(ValueError, match=r"c: expected shape \(B=2,\) or \(B=2, k\)"):
        constellation.linear_layer(np.zeros(3), np.zeros((2, 2)), a, 0.0)
    with pytest.raises(ValueError, match=r"means\[0, 1\] is nan"):
        constellation.linear_layer(np.zeros(2), np.ones((2, 2)), np.array([[0, np.nan], [0, 0]]),
                                   0.0)
    with pytest.raises(ValueError, match="unknown projection.*largest-multiplier"):
        constellation.linear_layer(np.zeros(2), np.ones((2, 2)), a, 0.0, projection="lsq")
