"""Bad input by class through the Python module (README "Bad input"): every class that applies
to the module raises ValueError with a message naming what and where, never a crash; the
legal cases (a semidefinite covariance for mc and tilting, an empty or unbounded region) give
their exact answers. The CLI's side of the same table is tests/cli/bad_input.py."""
import math

import numpy as np
import pytest

import constellation
from conftest import REPO

NETS = REPO / "datasets" / "networks"
ACAS = REPO / "datasets" / "acasxu" / "ACASXU_run2a_1_1_batch_2000.nnet"
NNET_OK = ["1,3,1,3,", "3,1,", "0,", "0,0,0,", "1,1,1,", "0,0,0,0,", "1,1,1,1,", "1,2,3,", "0,"]
I2 = np.eye(2)


def write(path, text):
    path.write_text(text)
    return path


# --- network files: not there, not a file, malformed, truncated, absurd, NaN


def test_network_files(tmp_path):
    with pytest.raises(ValueError, match=r"none\.json: cannot open file"):
        constellation.Network.load(tmp_path / "none.json")
    (tmp_path / "d.json").mkdir()
    with pytest.raises(ValueError, match=r"d\.json: is a directory, not a file"):
        constellation.Network.load(tmp_path / "d.json")
    with pytest.raises(ValueError, match=r"n\.onnx: unknown network format"):
        constellation.Network.load(tmp_path / "n.onnx")
    with pytest.raises(ValueError, match=r"e\.json: not valid JSON \(byte 1\)"):
        constellation.Network.load(write(tmp_path / "e.json", ""))
    with pytest.raises(ValueError, match=r"m\.json: not valid JSON \(byte 13\)"):
        constellation.Network.load(write(tmp_path / "m.json", '{"layers": ['))
    with pytest.raises(ValueError, match=r"o\.json: not valid JSON: .*overflow parsing '1e999'"):
        constellation.Network.load(
            write(tmp_path / "o.json", '{"layers": [{"weights": [[1e999]], "biases": [0]}]}'))
    with pytest.raises(ValueError, match=r"z\.json: layers: expected a non-empty array"):
        constellation.Network.load(write(tmp_path / "z.json", '{"layers": []}'))


def test_nnet_files(tmp_path):
    with pytest.raises(ValueError, match=r"t\.nnet: line 9: unexpected end of file, expected "
                                         r"layer 0 bias 0"):
        constellation.Network.load(write(tmp_path / "t.nnet", "\n".join(NNET_OK[:8]) + "\n"))
    with pytest.raises(ValueError, match=r"a\.nnet: line 51: .*is not a number"):
        constellation.Network.load(write(tmp_path / "a.nnet", ACAS.read_text()[:3000]))
    with pytest.raises(ValueError, match=r"n\.nnet: line 8: .*\('nan'\) is not finite"):
        constellation.Network.load(
            write(tmp_path / "n.nnet", "\n".join(NNET_OK[:7] + ["nan,2,3,", "0,"]) + "\n"))
    n = 1000  # a header claiming 1000 -> 10^8 -> 1: fails at the end of the file, no allocation
    zeros, ones = ",".join(["0"] * n) + ",", ",".join(["1"] * n) + ","
    absurd = [f"2,{n},1,100000000,", f"{n},100000000,1,", "0,", zeros, ones, zeros + "0,",
              ones + "1,"]
    with pytest.raises(ValueError, match=r"x\.nnet: line 8: unexpected end of file"):
        constellation.Network.load(write(tmp_path / "x.nnet", "\n".join(absurd) + "\n"))
    (tmp_path / "d.nnet").mkdir()
    with pytest.raises(ValueError, match=r"d\.nnet: is a directory, not a file"):
        constellation.Network.load(tmp_path / "d.nnet")


def test_network_arrays_with_infinities():
    with pytest.raises(ValueError, match=r"weights\[0\]\[0, 1\] is inf"):
        constellation.Network([np.array([[1.0, np.inf]])], [np.zeros(1)])
    with pytest.raises(ValueError, match=r"biases\[0\]\[0\] is nan"):
        constellation.Network([np.array([[1.0, 2.0]])], [np.array([np.nan])])


def test_save_to_an_unwritable_place(tmp_path):
    net = constellation.Network.load(NETS / "random_2x4x1_seed2.json")
    with pytest.raises(ValueError, match=r"cannot create the folder /proc/none"):
        net.save("/proc/none/x.json")


# --- prob: NaN and infinities in every field, sizes, covariances, regions

PROB_BAD = [
    ("mean-nan", dict(mean=[0, np.nan], covariance=I2), r"mean\[1\] is nan"),
    ("mean-inf", dict(mean=[np.inf, 0], covariance=I2), r"mean\[0\] is inf"),
    ("cov-nan", dict(mean=[0, 0], covariance=[[1, np.nan], [np.nan, 1]]),
     r"covariance\[0, 1\] is nan"),
    ("cov-inf", dict(mean=[0, 0], covariance=[[np.inf, 0], [0, 1]]), r"covariance\[0, 0\] is inf"),
    ("A-nan", dict(mean=[0, 0], covariance=I2, A=[[1, np.nan]], b=[0]), r"A\[0, 1\] is nan"),
    ("b-nan", dict(mean=[0, 0], covariance=I2, A=[[1, 1]], b=[np.nan]), r"prob: b\[0\] is nan"),
    ("upper-nan", dict(mean=[0, 0], covariance=I2, upper=[0, np.nan]), r"upper\[1\] is nan"),
    ("sizes", dict(mean=[0, 0, 0], covariance=I2), r"covariance: expected a 2-D array of shape "
                                                    r"\(d=3, d=3\)"),
    ("A-cols", dict(mean=[0, 0], covariance=I2, A=[[1, 1, 1]], b=[0]), r"A: expected .*\(m, d=2\)"),
    ("asymmetric", dict(mean=[0, 0], covariance=[[1, 0.5], [0.2, 1]]), r"not symmetric at \(0, 1\)"),
    ("indefinite", dict(mean=[0, 0], covariance=[[1, 2], [2, 1]]),
     r"not positive semidefinite \(eigenvalue -(1|0\.9999)"),
    ("zero-cov", dict(mean=[0, 0], covariance=np.zeros((2, 2))), r"covariance is zero"),
    ("semidefinite-genz", dict(mean=[0, 0], covariance=np.ones((2, 2)), estimator="genz"),
     r"genz needs a positive definite covariance; this one is only semidefinite"),
    ("samples", dict(mean=[0, 0], covariance=I2, samples=0), r"samples must be at least 1"),
    ("abs-error-nan", dict(mean=[0, 0], covariance=I2, estimator="genz", abs_error=math.nan),
     r"abs_error must be a finite number"),
    ("seed-negative", dict(mean=[0, 0], covariance=I2, seed=-1), r"seed"),
]


@pytest.mark.parametrize("kwargs,pattern", [c[1:] for c in PROB_BAD], ids=[c[0] for c in PROB_BAD])
def test_prob_bad_input_raises_value_error(kwargs, pattern):
    kwargs = dict(kwargs)
    mean, cov = kwargs.pop("mean"), kwargs.pop("covariance")
    with pytest.raises(ValueError, match=pattern):
        constellation.prob(np.asarray(mean, float), np.asarray(cov, float), **kwargs)


def test_prob_legal_edge_cases():
    # Semidefinite: mass on the line x = y; P(x <= 0, y <= 0) = P(x <= 0) = 1/2.
    r = constellation.prob(np.zeros(2), np.ones((2, 2)), upper=np.zeros(2), estimator="tilting")
    assert abs(r["probability"] - 0.5) < 1e-3
    r = constellation.prob(np.zeros(2), np.ones((2, 2)), upper=np.zeros(2))
    assert r["estimator"] == "mc" and abs(r["probability"] - 0.5) < 0.03
    # An empty box has mass 0, an unbounded one mass 1, exactly.
    r = constellation.prob(np.zeros(2), I2, lower=np.array([0.0, 1.0]), upper=np.array([1.0, 0.0]))
    assert r["probability"] == 0.0
    r = constellation.prob(np.zeros(2), I2, lower=np.full(2, -np.inf), upper=np.full(2, np.inf))
    assert r["probability"] == 1.0


# --- censor: NaN state and limit, semidefinite covariance, empty and massless boxes


def censor_args():
    net = constellation.Network.load(NETS / "random_2x4x1_seed2.json")
    return net, np.zeros((1, 0)), np.zeros((1, 2)), np.ones((1, 2))


def test_censor_bad_input_raises_value_error():
    net, s, m, sd = censor_args()
    with pytest.raises(ValueError, match=r"limit is nan \(it must be finite\)"):
        constellation.censor(net, s, m, sd, math.nan)
    with pytest.raises(ValueError, match=r"batch entry 0: .*covariance.*singular"):
        constellation.censor(net, s, m, np.ones((1, 2, 2)), 0.2)
    with pytest.raises(ValueError, match=r"batch entry 0: .*the box contains no mass"):
        constellation.censor(net, s, m, sd, 0.2, lower=np.full(2, 100.0), upper=np.full(2, 101.0))
    with pytest.raises(ValueError, match=r"batch entry 0: .*inverted or empty at index 0"):
        constellation.censor(net, s, m, sd, 0.2, lower=np.zeros(2), upper=np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match=r"lower\[0, 0\] is -inf"):
        constellation.censor(net, s, m, sd, 0.2, lower=np.array([[-np.inf, 0.0]]),
                             upper=np.ones((1, 2)))
    big = constellation.Network.load(NETS / "random_62x8x8x1_seed7.json")
    states = np.zeros((1, 60))
    states[0, 3] = np.nan
    with pytest.raises(ValueError, match=r"states\[0, 3\] is nan"):
        constellation.censor(big, states, m, sd, 0.2)
