#!/usr/bin/python3
"""Writes the reference cases of datasets/cdf-cases/README.md as `constellation prob` CASE files.

Each file: {"mean", "covariance", "A", "b"} and/or {"lower", "upper"} (null = ±infinity), plus
"name", "reference" (the value), "reference_abs_error" (how far it can be trusted, absolute),
"source" and "notes". Run from anywhere: `datasets/cdf-cases/make_cases.py`.
"""
import json
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
INF = None  # JSON null


def write(name, case):
    case = dict(name=name, **case)
    # One key per line, arrays compact (a d = 50 covariance stays 50 lines, not 2500).
    lines = []
    for k, v in case.items():
        if isinstance(v, list) and v and isinstance(v[0], list):
            body = ",\n  ".join(json.dumps(row) for row in v)
            lines.append(f' "{k}": [\n  {body}\n ]')
        else:
            lines.append(f' "{k}": {json.dumps(v)}')
    with open(os.path.join(HERE, name + ".json"), "w") as f:
        f.write("{\n" + ",\n".join(lines) + "\n}\n")


def box(mean, cov, lower, upper, ref, err, source, notes=""):
    return dict(mean=list(map(float, mean)), covariance=np.asarray(cov, float).tolist(),
                lower=lower, upper=upper, reference=ref, reference_abs_error=err, source=source,
                notes=notes)


def poly(mean, cov, A, b, ref, err, source, notes="", lower=None, upper=None):
    c = dict(mean=list(map(float, mean)), covariance=np.asarray(cov, float).tolist(),
             A=np.asarray(A, float).tolist(), b=list(map(float, b)), reference=ref,
             reference_abs_error=err, source=source, notes=notes)
    if lower is not None:
        c["lower"], c["upper"] = lower, upper
    return c


def equi(d, rho):
    S = np.full((d, d), rho)
    np.fill_diagonal(S, 1.0)
    return S


MVT = "cran/mvtnorm tests/Examples/mvtnorma-Ex.Rout.save"
# B1: Genz (1992) / mvtnorm R-News example.
R1 = [[1, 3 / 5, 1 / 3], [3 / 5, 1, 11 / 15], [1 / 3, 11 / 15, 1]]
write("B1", box([0, 0, 0], R1, [INF] * 3, [1, 4, 2], 0.8279848975, 1e-10,
                "Genz 1992; mvtnorm R-News example (" + MVT + ", published 0.8279847, error 2.658e-7)",
                "TVPACK(1e-12) and Miwa: 0.8279848975"))
write("B1o", box([0, 0, 0], R1, [0, 0, 0], [INF] * 3, 0.26876068085314925, 1e-16,
                 "identity (orthant, asin formula)", "same correlations, P(X > 0)"))
write("B2", box([0] * 5, equi(5, 0.5), [-1] * 5, [3] * 5, 0.58004765169601, 1e-13,
                "exact one-factor 1-D integral (published " + MVT + ": 0.5800051, error 2.697e-4)",
                "Miwa 0.5800476518"))
write("B2p", box([0] * 10, equi(10, 0.5), [-1] * 10, [3] * 10, 0.44971313399688, 1e-13,
                 "exact one-factor 1-D integral (computed for datasets/cdf-cases/README.md)",
                 "mvtnorm and scipy agree to ~1e-6"))
for d in (5, 10, 15):
    write(f"B3_d{d}", box([0] * d, equi(d, 0.5), [0] * d, [INF] * d, 1.0 / (d + 1), 1e-16,
                          "identity 1/(d+1): TruncatedNormal inst/tinytest (d=15), SciPy test_cdf_known, Botev 2017 §5.3"))
S4 = [[1, 2, 0], [2, 5, 0.5], [0, 0.5, 3]]
for i, (x, ref) in enumerate(zip([0, 0.5, 1, 1.5, 2],
                                 [0.0017866215, 0.0267142892, 0.0857098761, 0.1063242573, 0.2501068509])):
    y, z = 3 * x - 2, x + math.cos(3 * x - 2)
    write(f"B4_{i}", box([1, 3, 2], S4, [INF] * 3, [x, y, z], ref, 5e-6,
                         "scipy/stats/tests/test_multivariate.py test_R_values (R mnormt::pmnorm, test atol 2e-5)",
                         "scipy 1.10.1 maximum abs diff 2.6e-6; upper = (x, 3x-2, x + cos(3x-2))"))
for i, (x, ref) in enumerate(zip([0, 0.5, 1, 1.5, 2],
                                 [0.01262147, 0.05838989, 0.18389571, 0.40696599, 0.66470577])):
    write(f"B5_{i}", box([1, 3], [[1, 2], [2, 5]], [INF] * 2, [x, 3 * x - 2], ref, 5e-9,
                         "scipy/stats/tests/test_multivariate.py test_R_values, 2-D (atol 1e-5)",
                         "8 published decimals; scipy maximum abs diff 4.9e-9"))
write("B6", box([-5, -10], [[1, 1], [1, 2]], [-4.048, -10], [4.048, -9], 0.042105545709399, 1e-14,
                "mvtnorm tests/bugfix-tests.Rout.save (error 1e-15)", "confirmed 0.042105545709399"))
R7 = [[1, .39012287958164832, -.11879248158982872],
      [.39012287958164832, 1, .23933455463351394],
      [-.11879248158982872, .23933455463351394, 1]]
TV = "mvtnorm tests/regtest-TVPACK.Rout.save (correlation from set.seed(29))"
write("B7a", box([0, 0, 0], R7, [INF] * 3,
                 [4.3954353539257012, 0.9170962264341237, 1.4819643030965570], 0.77339489144183, 1e-13,
                 TV, "TVPACK(1e-14); GB 0.7733949"))
write("B7b", box([0, 0, 0], R7, [0.48156219085020552, 0.17479222173893694, 0.21838764044547326],
                 [INF] * 3, 0.082715586017698, 1e-13, TV, "TVPACK(1e-14); published GB 0.0827153"))
write("B7c", box([12.9771576258809596, 16.2986151679399036, 0.7335442452801777], R7, [INF] * 3,
                 [14.1332748713938745, 18.0879451858964515, 1.2169076520128561], 0.58243400598910, 1e-13,
                 TV, "TVPACK(1e-14); the published GB value 0.5824373 is 3.3e-6 off"))
B8 = {2: 0.01489631388606450747510203, 3: 0.001077321645861562743078148,
      5: 2.451691596984394242873498e-6, 10: 8.56248967736346261889415e-15,
      20: 1.779997766416905936339532e-38, 50: 2.137302826361027523140585e-153}
for d, ref in B8.items():
    Q = 0.5 * (np.eye(d) + np.ones((d, d)))
    # 20 and 50: the 25-digit values are not confirmed (tilting differs by 1.1e-4 and 7e-5).
    err = ref * (1e-12 if d <= 10 else 2e-4)
    S = np.linalg.inv(Q)
    write(f"B8_d{d}", box([0] * d, (S + S.T) / 2, [0.5] * d, [1] * d, ref, err,
                          "Botev 2017 §5.1 Example I, 25-digit values transcribed in lhd23/orthant_solver results/validation.md",
                          "precision matrix (I + 11')/2, box [1/2, 1]^d"))
B9 = {2: 0.09121878147964991547559589, 3: 0.02307072735939417709903235, 5: 1.4884605555e-3,
      10: 1.3490026225e-6}
for d, ref in B9.items():
    Q = np.array([[2.0 ** -abs(i - j) if 2 * abs(i - j) <= d else 0.0 for j in range(d)]
                  for i in range(d)])
    err = 3.3e-11 if d == 5 else (6.2e-14 if d == 10 else 1e-16)
    S = np.linalg.inv(Q)
    write(f"B9_d{d}", box([0] * d, (S + S.T) / 2, [0] * d, [1] * d, ref, err,
                          "Botev 2017 §5.1 Example II (d = 2, 3 transcribed; d = 5, 10 computed for datasets/cdf-cases/README.md)",
                          "precision 2^-|i-j| within |i-j| <= d/2, box [0, 1]^d"))
write("B10", box([0] * 25, equi(25, 0.5), [5] * 25, [INF] * 25, 3.0264669866e-17, 1e-26,
                 "Botev's mvNqmc.m example; exact one-factor log-scale quadrature (datasets/cdf-cases/README.md)",
                 "ln = -38.036550653; GB -9.8 %, scipy -20 %"))
write("B11", box([0] * 10, equi(10, 0.5), [3] * 10, [INF] * 10, 1.3613003743e-7, 1e-17,
                 "one-factor exact (datasets/cdf-cases/README.md)", "GB 1.36136e-7, scipy -0.13 %"))
I2, I3 = np.eye(2), np.eye(3)
write("P1", poly([0, 0], I2, [[-1, 0], [0, -1], [1, 1]], [0, 0, 1], 0.0677300307008491, 1e-16,
                 "Owen's T: 2(1/8 - T(1/sqrt 2, 1)); dblquad agrees to 1e-15", "x >= 0, y >= 0, x + y <= 1"))
write("P2", poly([0, 0], I2, [[-1, 0], [0, -1], [-1, 1]], [0, 0, 0], 0.125, 1e-17, "angle / 2 pi",
                 "45 degree wedge"))
write("P2b", poly([0, 0], I2, [[-1, 0], [0, -1], [-1, -1]], [0, 0, 0], 0.25, 1e-17, "quadrant",
                  "third row redundant"))
for r, ref in ((1, 0.4231530446692407), (2, 0.8878168857219026)):
    A = [[math.cos(k * math.pi / 3), math.sin(k * math.pi / 3)] for k in range(6)]
    write(f"P3_r{r}", poly([0, 0], I2, A, [r] * 6, ref, 1e-16, "1 - 12 T(r, 1/sqrt 3)",
                           f"regular hexagon, inradius {r}"))
write("P4", poly([0.5, -0.3], [[2, 0.6], [0.6, 1]], [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1]],
                 [2, 1, 1.5, 1, 2.5], 0.509573733565649, 1e-14, "Owen's T decomposition = dblquad (1e-14)"))
write("P5", poly([0, 0], I2, [[-1, 0], [0, -1], [1, 1]], [-4, -4, 9], 9.437288314716792e-10, 1e-23,
                 "log-scale slice quadrature = dblquad", "x >= 4, y >= 4, x + y <= 9"))
write("P5b", poly([0, 0], I2, [[-1, 0], [0, -1], [1, 1]], [-10, -10, 21], 5.804246104641045e-47,
                  1e-60, "slice quadrature (Owen's T decomposition fails in datasets/cdf-cases/README.md)",
                  "x >= 10, y >= 10, x + y <= 21"))
write("P6", poly([0, 0, 0], I3, [[-1, 0, 0], [0, -1, 0], [0, 0, -1], [1, 1, 1]], [0, 0, 0, 1],
                 0.009135573425445707, 1e-16, "1-D quadrature over z3 of exact 2-D slices", "simplex"))
write("P7", poly([0.2, -0.1, 0.3], [[1, .5, .2], [.5, 2, -.3], [.2, -.3, 1.5]], [[1, 1, 1]], [1],
                 0.17379032942129446, 1e-16, "1-D quadrature over z3 of exact 2-D slices",
                 "cut cube: -1 <= x_i <= 1 and x1 + x2 + x3 <= 1", lower=[-1, -1, -1], upper=[1, 1, 1]))
for d in (5, 10):
    A = np.zeros((2 * d - 1, d))
    for i in range(d - 1):
        A[i, i + 1], A[i, i] = 1, -1
    for i in range(d):
        A[d - 1 + i, i] = -1
    write(f"P8_d{d}", poly([0] * d, np.eye(d), A, [0] * (2 * d - 1), 1 / (2 ** d * math.factorial(d)),
                           1e-16 / (2 ** d * math.factorial(d)), "exchangeability: 1/(2^d d!)",
                           "x_{i+1} - x_i <= 0 and -x_i <= 0; mvtnorm d=10 -29 %, scipy -14 %"))
for d in (5, 10):
    rows = []
    for i in range(d):
        for j in range(i + 1, d):
            r = [0.0] * d
            r[j], r[i] = 1.0, -1.0
            rows.append(r)
    write(f"P9_d{d}", poly([0] * d, np.eye(d), rows, [0] * len(rows), 1 / math.factorial(d),
                           1e-16 / math.factorial(d), "exchangeability: 1/d!", "all pairwise orders"))
# P8_d12: the ordering polytope at d = 12, mass 5.1e-13, where a lattice's error bar fails
# (far tail with m > d); the reliability tests (tests/mass_estimator_test.cpp) use it.
d = 12
A = np.zeros((2 * d - 1, d))
for i in range(d - 1):
    A[i, i + 1], A[i, i] = 1, -1
for i in range(d):
    A[d - 1 + i, i] = -1
write("P8_d12", poly([0] * d, np.eye(d), A, [0] * (2 * d - 1), 1 / (2 ** d * math.factorial(d)),
                     1e-16 / (2 ** d * math.factorial(d)), "exchangeability: 1/(2^d d!)",
                     "x_{i+1} - x_i <= 0 and -x_i <= 0 (m = 23); genz at default settings "
                     "reported 4.95e-15 +- 7.0e-15 before its reliability rule"))
# B12: d = 15 equicorrelated (rho = 1/2) orthant x_i >= 5/2 with 14 redundant rows
# x_i + x_{i+1} >= 5 (implied by the box): m > d in a tail of mass 1.005e-6. Reference: the
# one-factor integral (scipy.integrate.quad, epsrel 1e-13, log-space integrand), cross-checked
# with R mvtnorm 1.1-3 on the orthant alone (the redundant rows do not change the region).
d = 15
rows = []
for i in range(d - 1):
    r = [0.0] * d
    r[i], r[i + 1] = -1.0, -1.0
    rows.append(r)
write("B12", poly([0] * d, equi(d, 0.5), rows, [-5.0] * (d - 1), 1.0051120113459475e-06, 1e-16,
                  "one-factor integral (scipy quad, epsrel 1e-13; datasets/cdf-cases/README.md)",
                  "x_i >= 2.5 with redundant rows x_i + x_{i+1} >= 5; mvtnorm (orthant) agrees",
                  lower=[2.5] * d, upper=[INF] * d))
