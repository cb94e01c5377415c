"""Bad input by class: every command that reads outside data, against one table of cases.

Each case runs `constellation ARGS` on a small fixture (written to a temporary folder) and checks
the exit code (0 ok, 2 bad command line, 3 bad input; never 4, a crash or a hang), that a
failing run prints nothing on stdout and one `constellation: error: ...` line naming what and
where on stderr (matched by a regular expression), and, for the inputs that are legal (a
semidefinite covariance in `prob`, an empty or unbounded region), the JSON answer.

Run by CTest as `cli:bad_input` (tests/cli/bad_input.cmake, CONSTELLATION_CLI = the binary).
By hand, from the repository root:

    /usr/bin/python3 -m pytest -q tests/cli/bad_input.py              # the checks
    /usr/bin/python3 tests/cli/bad_input.py --markdown                # README's "Bad input" table

The table in README.md is this script's --markdown output: the messages in it are the tool's.
"""
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = REPO / "datasets"
NET = DATA / "networks" / "random_2x4x1_seed2.json"  # 2 -> 4 -> 1
QUERY = DATA / "queries" / "small_2x4x1.json"
ACAS = DATA / "acasxu" / "ACASXU_run2a_1_1_batch_2000.nnet"
TIMEOUT = 60


def cli_path():
    return pathlib.Path(os.environ.get("CONSTELLATION_CLI",
                                       REPO / "build" / "release" / "bin" / "constellation"))


def query(**fields):
    """QUERY.json text: the small shipped query's fields, overridden (None drops a field)."""
    q = {"network": str(NET), "mean": [0.0, 0.0], "std": [1.0, 1.0], "limit": 0.2}
    for k, v in fields.items():
        if v is None:
            q.pop(k, None)
        else:
            q[k] = v
    return json.dumps(q)


def case_file(**fields):
    """CASE.json text for `prob`: a standard 2-D Gaussian and the quadrant x <= 0."""
    c = {"mean": [0.0, 0.0], "covariance": [[1.0, 0.0], [0.0, 1.0]], "upper": [0.0, 0.0]}
    for k, v in fields.items():
        if v is None:
            c.pop(k, None)
        else:
            c[k] = v
    return json.dumps(c)


def net_json(layers):
    return json.dumps({"layers": layers})


def nnet(lines):
    """An .nnet file (1 layer, 3 inputs, 1 output unless the lines say otherwise)."""
    return "\n".join(lines) + "\n"


# A valid 3 -> 1 .nnet: header, sizes, flag, mins, maxs, means, ranges, weights, bias.
NNET_OK = ["1,3,1,3,", "3,1,", "0,", "0,0,0,", "1,1,1,", "0,0,0,0,", "1,1,1,1,", "1,2,3,", "0,"]


def nnet_absurd():
    """A header claiming a 1000 -> 10^8 -> 1 network (8 * 10^11 bytes of weights) in 4 kB."""
    n = 1000
    zeros, ones = ",".join(["0"] * n) + ",", ",".join(["1"] * n) + ","
    return nnet([f"2,{n},1,100000000,", f"{n},100000000,1,", "0,", zeros, ones, zeros + "0,",
                 ones + "1,"])


def acas_truncated():
    return ACAS.read_text()[:3000]


class Case:
    """One bad input: its class, the command, the fixture files, and what must come out."""

    def __init__(self, cid, klass, args, exit_code, stderr=None, files=None, checks=None,
                 dirs=()):
        self.id = cid
        self.klass = klass
        self.args = args
        self.exit = exit_code
        self.stderr = stderr
        self.files = files or {}
        self.checks = checks or {}
        self.dirs = dirs

    def run(self, cli, tmp):
        for name, text in self.files.items():
            (tmp / name).write_text(text() if callable(text) else text)
        for d in self.dirs:
            (tmp / d).mkdir(exist_ok=True)
        args = [a.format(tmp=tmp, data=DATA, net=NET, query=QUERY, acas=ACAS) for a in self.args]
        return subprocess.run([str(cli)] + args, capture_output=True, text=True, timeout=TIMEOUT,
                              cwd=tmp)


Q = "{tmp}/q.json"
C = "{tmp}/c.json"
EVAL = ["eval", "{tmp}/net.json", "--input", "1,2"]

CASES = [
    # --- files that are not there, not readable as files, or empty
    Case("net-missing", "file not there", ["eval", "{tmp}/none.json", "--input", "1,2"], 3,
         r"none\.json: cannot open file"),
    Case("query-missing", "file not there", ["sample", "{tmp}/none.json"], 3,
         r"none\.json: cannot open file"),
    Case("case-missing", "file not there", ["prob", "{tmp}/none.json"], 3,
         r"none\.json: cannot open file"),
    Case("query-network-missing", "file not there", ["mass", Q], 3,
         r"q\.json: network: network file '.*none\.json' does not exist",
         files={"q.json": query(network="none.json")}),
    Case("net-directory", "not a readable file", ["eval", "{tmp}/d.json", "--input", "1,2"], 3,
         r"d\.json: is a directory, not a file", dirs=["d.json"]),
    Case("nnet-directory", "not a readable file", ["eval", "{tmp}/d.nnet", "--input", "1"], 3,
         r"d\.nnet: is a directory, not a file", dirs=["d.nnet"]),
    Case("query-directory", "not a readable file", ["leaves", "{tmp}/d.json"], 3,
         r"d\.json: is a directory, not a file", dirs=["d.json"]),
    Case("net-empty", "empty file", EVAL, 3,
         r"net\.json: not valid JSON \(byte 1\).*unexpected end of input", files={"net.json": ""}),
    Case("nnet-empty", "empty file", ["eval", "{tmp}/n.nnet", "--input", "1"], 3,
         r"n\.nnet: line 1: unexpected end of file, expected header", files={"n.nnet": ""}),
    Case("net-format", "unknown file format", ["bounds", "{tmp}/n.onnx", "--lower", "0",
                                               "--upper", "1"], 3,
         r"n\.onnx: unknown network format '\.onnx' \(expected \.json or \.nnet\)"),
    # --- malformed JSON and wrong top-level or field types
    Case("net-malformed", "malformed JSON", EVAL, 3,
         r"net\.json: not valid JSON \(byte 13\)", files={"net.json": '{"layers": ['}),
    Case("query-malformed", "malformed JSON", ["sample", Q], 3,
         r"q\.json: not valid JSON \(byte \d+\)", files={"q.json": query()[:-1]}),
    Case("case-malformed", "malformed JSON", ["prob", C], 3,
         r"c\.json: not valid JSON \(byte \d+\)", files={"c.json": '{"mean": [0, 0],}'}),
    Case("net-deep", "malformed JSON", EVAL, 3, r"net\.json: not valid JSON",
         files={"net.json": "[" * 100000}),
    Case("net-toplevel", "wrong type", EVAL, 3, r"net\.json: expected a JSON object",
         files={"net.json": "[1, 2]"}),
    Case("net-weights-type", "wrong type", EVAL, 3,
         r"net\.json: layers\[0\]\.weights: expected an array of rows",
         files={"net.json": net_json([{"weights": 5, "biases": [0]}])}),
    Case("query-mean-type", "wrong type", ["sample", Q], 3,
         r"q\.json: mean: expected an array of numbers", files={"q.json": query(mean=5)}),
    Case("query-limit-type", "wrong type", ["mass", Q], 3,
         r'q\.json: limit: expected a number, got "abc"', files={"q.json": query(limit="abc")}),
    Case("query-network-type", "wrong type", ["sample", Q], 3,
         r"q\.json: network: expected a file path string", files={"q.json": query(network=5)}),
    Case("case-cov-type", "wrong type", ["prob", C], 3,
         r"c\.json: covariance\[1\]\[0\]: expected a number, got null",
         files={"c.json": case_file(covariance=[[1, 0], [None, 1]])}),
    # --- missing and unknown fields
    Case("net-no-layers", "missing field", EVAL, 3, r"net\.json: missing field 'layers'",
         files={"net.json": "{}"}),
    Case("query-no-limit", "missing field", ["sample", Q], 3, r"q\.json: missing field 'limit'",
         files={"q.json": query(limit=None)}),
    Case("query-no-cov", "missing field", ["sample", Q], 3,
         r"q\.json: covariance/std: missing: give 'covariance' or 'std'",
         files={"q.json": query(std=None)}),
    Case("case-b-without-A", "missing field", ["prob", C], 3,
         r"c\.json: 'b' is given without 'A'", files={"c.json": case_file(b=[0])}),
    Case("query-typo", "unknown field", ["sample", Q], 3,
         r"q\.json: unknown field 'stds' \(known: network, state, mean",
         files={"q.json": query(stds=[1, 1])}),
    # --- NaN and infinities, field by field (JSON has no NaN: the literal is a syntax error,
    # 1e999 overflows, and the strings "nan"/"inf" are accepted only where a limit may be infinite)
    Case("net-weight-nan", "NaN / infinity: network weights", EVAL, 3,
         r"net\.json: not valid JSON \(byte \d+\).*invalid literal",
         files={"net.json": '{"layers": [{"weights": [[1, NaN]], "biases": [0]}]}'}),
    Case("net-weight-inf", "NaN / infinity: network weights", EVAL, 3,
         r"net\.json: not valid JSON: .*number overflow parsing '1e999'",
         files={"net.json": '{"layers": [{"weights": [[1, 1e999]], "biases": [0]}]}'}),
    Case("net-bias-string-nan", "NaN / infinity: network weights", EVAL, 3,
         r'net\.json: layers\[0\]\.biases\[0\]: expected a number, got "nan"',
         files={"net.json": net_json([{"weights": [[1, 2]], "biases": ["nan"]}])}),
    Case("net-domain-nan", "NaN / infinity: network input domain", EVAL, 3,
         r"net\.json: input_lower\[0\]: value is NaN",
         files={"net.json": json.dumps({"layers": [{"weights": [[1, 2]], "biases": [0]}],
                                        "input_lower": ["nan", 0], "input_upper": [1, 1]})}),
    Case("nnet-weight-nan", "NaN / infinity: network weights", ["eval", "{tmp}/n.nnet",
                                                                "--input", "1,1,1"], 3,
         r"n\.nnet: line 8: layer 0 weights, row 0: item 0 \('nan'\) is not finite",
         files={"n.nnet": nnet(NNET_OK[:7] + ["nan,2,3,", "0,"])}),
    Case("nnet-bias-inf", "NaN / infinity: network weights", ["eval", "{tmp}/n.nnet",
                                                              "--input", "1,1,1"], 3,
         r"n\.nnet: line 9: layer 0 bias 0: item 0 \('inf'\) is not finite",
         files={"n.nnet": nnet(NNET_OK[:8] + ["inf,"])}),
    Case("nnet-mean-nan", "NaN / infinity: network normalisation", ["eval", "{tmp}/n.nnet",
                                                                    "--input", "1,1,1"], 3,
         r"n\.nnet: line 6: input and output means: item 1 \('nan'\) is not finite",
         files={"n.nnet": nnet(NNET_OK[:5] + ["0,nan,0,0,"] + NNET_OK[6:])}),
    Case("query-mean-nan", "NaN / infinity: policy mean", ["sample", Q], 3,
         r'q\.json: mean\[1\]: expected a number, got "nan"',
         files={"q.json": query(mean=[0, "nan"])}),
    Case("query-mean-inf", "NaN / infinity: policy mean", ["sample", Q], 3,
         r"q\.json: not valid JSON: .*number overflow",
         files={"q.json": query().replace('"mean": [0.0, 0.0]', '"mean": [0.0, -1e999]')}),
    Case("query-std-inf", "NaN / infinity: covariance / std", ["sample", Q], 3,
         r'q\.json: std\[0\]: expected a number, got "inf"', files={"q.json": query(std=["inf", 1])}),
    Case("query-std-overflow", "NaN / infinity: covariance / std", ["sample", Q], 3,
         r"q\.json: std\[0\] = 1e\+300: its square \(the variance\) is not a positive finite double",
         files={"q.json": query(std=[1e300, 1])}),
    Case("query-cov-nan", "NaN / infinity: covariance / std", ["mass", Q], 3,
         r'q\.json: covariance\[0\]\[1\]: expected a number, got "nan"',
         files={"q.json": query(std=None, covariance=[[1, "nan"], [0, 1]])}),
    Case("case-cov-inf", "NaN / infinity: covariance / std", ["prob", C], 3,
         r"c\.json: not valid JSON: .*number overflow",
         files={"c.json": case_file().replace("[1.0, 0.0], [0.0, 1.0]",
                                              "[1.0, 0.0], [0.0, 1e999]")}),
    Case("case-mean-nan", "NaN / infinity: policy mean", ["prob", C], 3,
         r'c\.json: mean\[0\]: expected a number, got "nan"',
         files={"c.json": case_file(mean=["nan", 0])}),
    Case("case-bound-nan", "NaN / infinity: region bounds", ["prob", C], 3,
         r"c\.json: upper\[1\]: value is NaN", files={"c.json": case_file(upper=[0, "nan"])}),
    Case("case-A-nan", "NaN / infinity: region bounds", ["prob", C], 3,
         r'c\.json: A\[0\]\[1\]: expected a number, got "nan"',
         files={"c.json": case_file(A=[[1, "nan"]], b=[0])}),
    Case("query-box-inf", "NaN / infinity: box bounds", ["sample", Q], 3,
         r'q\.json: lower\[0\]: expected a number, got "-inf"',
         files={"q.json": query(lower=["-inf", 0], upper=[1, 1])}),
    Case("query-state-nan", "NaN / infinity: state", ["sample", Q], 3,
         r'q\.json: state\[0\]: expected a number, got "nan"',
         files={"q.json": query(network=str(DATA / "networks" / "random_62x8x8x1_seed7.json"),
                                state=["nan"] + [0] * 59)}),
    Case("limit-nan", "NaN limit", ["sample", Q], 3, r"q\.json: limit: is NaN",
         files={"q.json": query(limit="nan")}),
    Case("limit-inf", "NaN limit", ["mass", Q], 3,
         r"q\.json: limit: must be a finite number, got inf", files={"q.json": query(limit="inf")}),
    Case("cli-input-nan", "NaN / infinity: command-line vectors", ["eval", "{net}", "--input",
                                                                   "nan,1"], 3,
         r"--input: item 0 \('nan'\) is not a finite number"),
    Case("eval-overflow", "NaN / infinity: command-line vectors", ["eval", "{net}", "--input",
                                                                  "1e308,-1e308"], 3,
         r"the output of .* overflows at this input"),
    Case("cli-box-inf", "NaN / infinity: command-line vectors", ["bounds", "{net}", "--lower",
                                                                 "-inf,0", "--upper", "1,1"], 3,
         r"--lower: item 0 \('-inf'\) is not a finite number"),
    Case("option-nan", "NaN / infinity: options", ["sample", "{query}", "--time-limit-ms", "nan"],
         3, r"--time-limit-ms: must be a finite number >= 0, 0 for none \(got nan\)"),
    Case("option-abs-error-nan", "NaN / infinity: options", ["prob", "{data}/cdf-cases/B1.json",
                                                             "--abs-error", "nan"], 3,
         r"options: abs_error must be a finite number ≥ 0, got nan"),
    Case("option-scale-inf", "NaN / infinity: options", ["random-network", "--sizes", "2,2",
                                                         "--seed", "1", "--scale", "inf"], 3,
         r"--scale: inf is not finite and positive"),
    # --- mismatched sizes
    Case("net-bias-size", "mismatched sizes", EVAL, 3,
         r"net\.json: layers\[0\]\.biases: 2 entries, but weights have 1 rows",
         files={"net.json": net_json([{"weights": [[1, 2]], "biases": [0, 1]}])}),
    Case("net-chain", "mismatched sizes", EVAL, 3,
         r"net\.json: layers\[1\]\.weights: 2 columns, but layers\[0\] has 1 outputs",
         files={"net.json": net_json([{"weights": [[1, 2]], "biases": [0]},
                                      {"weights": [[1, 2]], "biases": [0]}])}),
    Case("net-ragged", "mismatched sizes", EVAL, 3,
         r"net\.json: layers\[0\]\.weights\[1\]: ragged matrix: row has 1 entries, row 0 has 2",
         files={"net.json": net_json([{"weights": [[1, 2], [3]], "biases": [0, 0]}])}),
    Case("nnet-row-size", "mismatched sizes", ["eval", "{tmp}/n.nnet", "--input", "1,1,1"], 3,
         r"n\.nnet: line 8: layer 0 weights, row 0 has 2 values, expected 3",
         files={"n.nnet": nnet(NNET_OK[:7] + ["1,2,", "0,"])}),
    Case("query-std-size", "mismatched sizes", ["sample", Q], 3,
         r"q\.json: std: has size 3 but mean has size 2", files={"q.json": query(std=[1, 1, 1])}),
    Case("query-state-size", "mismatched sizes", ["sample", Q], 3,
         r"q\.json: state: has size 1, but the network takes 2 inputs and the policy has 2 "
         r"actions", files={"q.json": query(state=[1])}),
    Case("query-box-size", "mismatched sizes", ["sample", Q], 3,
         r"q\.json: lower: has size 1, but mean has size 2",
         files={"q.json": query(lower=[0], upper=[1, 1])}),
    Case("case-cov-shape", "mismatched sizes", ["prob", C], 3,
         r"c\.json: mean has size 3 but covariance is 2x2",
         files={"c.json": case_file(mean=[0, 0, 0])}),
    Case("case-A-cols", "mismatched sizes", ["prob", C], 3,
         r"c\.json: A has 3 columns but mean has size 2",
         files={"c.json": case_file(A=[[1, 1, 1]], b=[0])}),
    Case("cli-input-size", "mismatched sizes", ["eval", "{net}", "--input", "1,2,3"], 3,
         r"--input has 3 entries, the network .*random_2x4x1_seed2\.json takes 2 inputs"),
    Case("cli-box-size", "mismatched sizes", ["bounds", "{net}", "--lower", "0,0", "--upper",
                                              "1"], 3, r"--upper has 1 entries but --lower has 2"),
    # --- covariances: not symmetric, not PSD, semidefinite (legal for prob's mc and tilting)
    Case("cov-asymmetric", "covariance not symmetric", ["sample", Q], 3,
         r"q\.json: covariance: covariance is not symmetric at \(0, 1\): 0\.5 vs 0\.2",
         files={"q.json": query(std=None, covariance=[[1, 0.5], [0.2, 1]])}),
    Case("cov-indefinite-query", "covariance not positive semidefinite", ["sample", Q], 3,
         r"q\.json: covariance: covariance is not positive semidefinite \(eigenvalue -(1|0\.9999)",
         files={"q.json": query(std=None, covariance=[[1, 2], [2, 1]])}),
    Case("cov-indefinite-case", "covariance not positive semidefinite", ["prob", C], 3,
         r"c\.json: covariance is not positive semidefinite \(eigenvalue -(1|0\.9999)",
         files={"c.json": case_file(covariance=[[1, 2], [2, 1]])}),
    Case("cov-semidefinite-query", "covariance semidefinite", ["mass", Q], 3,
         r"q\.json: covariance: covariance is singular \(smallest eigenvalue 0\); this method "
         r"needs a positive definite covariance",
         files={"q.json": query(std=None, covariance=[[1, 1], [1, 1]])}),
    Case("cov-semidefinite-prob", "covariance semidefinite", ["prob", C], 0,
         checks={"estimator": "mc", "probability": (0.47, 0.53)},
         files={"c.json": case_file(covariance=[[1, 1], [1, 1]])}),
    Case("cov-semidefinite-prob-tilting", "covariance semidefinite",
         ["prob", C, "--estimator", "tilting"], 0,
         checks={"estimator": "tilting", "probability": (0.499, 0.501)},
         files={"c.json": case_file(covariance=[[1, 1], [1, 1]])}),
    Case("cov-semidefinite-prob-genz", "covariance semidefinite",
         ["prob", C, "--estimator", "genz"], 3,
         r"genz needs a positive definite covariance; this one is only semidefinite \(rank 1 < "
         r"d = 2\); use mc", files={"c.json": case_file(covariance=[[1, 1], [1, 1]])}),
    Case("cov-zero", "covariance semidefinite", ["prob", C], 3, r"c\.json: covariance is zero",
         files={"c.json": case_file(covariance=[[0, 0], [0, 0]])}),
    Case("std-zero", "covariance semidefinite", ["sample", Q], 3,
         r"q\.json: std\[1\] = 0 is not a positive finite number",
         files={"q.json": query(std=[1, 0])}),
    # --- empty, inverted, massless and unbounded boxes
    Case("box-empty-query", "empty box", ["sample", Q], 3,
         r"q\.json: lower/upper: the box is inverted or empty at index 0: lower\[0\] = 0 is not "
         r"below upper\[0\] = 0", files={"q.json": query(lower=[0, 0], upper=[0, 1])}),
    Case("box-inverted-bounds", "empty box", ["bounds", "{net}", "--lower", "1,0", "--upper",
                                              "0,1"], 3,
         r"--lower/--upper box: lower\[0\] = 1 is not below upper\[0\] = 0"),
    Case("box-massless", "empty box", ["sample", Q], 3,
         r"q\.json: lower/upper: the box contains no mass under the policy",
         files={"q.json": query(lower=[100, 100], upper=[101, 101])}),
    Case("box-empty-prob", "empty box", ["prob", C], 0, checks={"probability": (0.0, 0.0)},
         files={"c.json": case_file(lower=[0, 1], upper=[1, 0])}),
    Case("box-unbounded-prob", "unbounded box", ["prob", C], 0,
         checks={"probability": (1.0, 1.0)},
         files={"c.json": case_file(lower=[None, None], upper=[None, None])}),
    Case("box-unbounded-query", "unbounded box", ["sample", Q], 3,
         r"q\.json: lower\[0\]: expected a number, got null",
         files={"q.json": query(lower=[None, 0], upper=[1, 1])}),
    # --- networks with zero layers or absurd sizes, truncated .nnet files
    Case("net-zero-layers", "zero layers", EVAL, 3,
         r"net\.json: layers: expected a non-empty array of layers",
         files={"net.json": net_json([])}),
    Case("net-empty-matrix", "zero layers", EVAL, 3, r"net\.json: layers\[0\]\.weights: empty matrix",
         files={"net.json": net_json([{"weights": [], "biases": []}])}),
    Case("nnet-zero-layers", "zero layers", ["eval", "{tmp}/n.nnet", "--input", "1"], 3,
         r"n\.nnet: line 1: number of layers must be a positive integer, got 0",
         files={"n.nnet": nnet(["0,1,1,1,", "1,"])}),
    Case("nnet-absurd", "absurd sizes", ["eval", "{tmp}/n.nnet", "--input", "1"], 3,
         r"n\.nnet: line 8: unexpected end of file, expected layer 0 weights, row 0",
         files={"n.nnet": nnet_absurd}),
    Case("nnet-size-range", "absurd sizes", ["eval", "{tmp}/n.nnet", "--input", "1"], 3,
         r"n\.nnet: line 1: input size must be a positive integer, got 1000000000",
         files={"n.nnet": nnet(["1,1000000000,1,1000000000,"])}),
    Case("random-network-absurd", "absurd sizes", ["random-network", "--sizes",
                                                   "100000000,100000000,1", "--seed", "1"], 3,
         r"--sizes: item 0 \(100000000\) is not a positive integer layer width"),
    Case("nnet-truncated", "truncated .nnet", ["eval", "{tmp}/n.nnet", "--input", "1,1,1"], 3,
         r"n\.nnet: line 9: unexpected end of file, expected layer 0 bias 0",
         files={"n.nnet": nnet(NNET_OK[:8])}),
    Case("nnet-truncated-midline", "truncated .nnet", ["eval", "{tmp}/a.nnet", "--input",
                                                       "0,0,0,0,0"], 3,
         r"a\.nnet: line 51: layer 0 weights, row 40: item 1 \('-5\.72182e'\) is not a number",
         files={"a.nnet": acas_truncated}),
    Case("nnet-trailing", "truncated .nnet", ["eval", "{tmp}/n.nnet", "--input", "1,1,1"], 3,
         r"n\.nnet: line 10: unexpected content after the last bias",
         files={"n.nnet": nnet(NNET_OK + ["5,"])}),
    Case("nnet-range-zero", "truncated .nnet", ["eval", "{tmp}/n.nnet", "--input", "1,1,1"], 3,
         r"n\.nnet: line 7: range 0 is zero",
         files={"n.nnet": nnet(NNET_OK[:6] + ["0,1,1,1,"] + NNET_OK[7:])}),
    # --- option values out of range (checked before any work)
    Case("option-count", "option out of range", ["sample", "{query}", "--count", "0"], 3,
         r"--count: must be at least 1 \(got 0\)"),
    Case("option-nodes", "option out of range", ["mass", "{query}", "--nodes", "-1"], 3,
         r"--nodes: must be >= 0 \(got -1\)"),
    Case("option-node-budget", "option out of range", ["leaves", "{query}", "--node-budget", "0"],
         3, r"options: node_budget: must be ≥ 1, got 0"),
    Case("option-samples", "option out of range", ["prob", "{data}/cdf-cases/B1.json",
                                                   "--samples", "0"], 3,
         r"options: samples must be at least 1, got 0"),
    Case("option-auto-draws", "option out of range", ["sample", "{query}", "--mode", "auto",
                                                      "--auto-rejection-draws", "-3"], 3,
         r"--auto-rejection-draws: must be -2 \(by counted work\), -1 \(online\) or >= 0 \(got -3\)"),
    Case("option-seed-negative", "option out of range", ["prob", "{data}/cdf-cases/B1.json",
                                                         "--seed", "-1"], 2,
         r"--seed: must be a non-negative integer \(got -1\)"),
    Case("option-count-overflow", "option out of range", ["sample", "{query}", "--count",
                                                          "99999999999999999999"], 2,
         r"Could not convert: --count = 99999999999999999999"),
    Case("option-study-dims", "option out of range", ["study-complexity", "--dims", "0",
                                                      "--quiet"], 3,
         r"--dims: need at least one dimension, each >= 1"),
    Case("option-study-masses", "option out of range", ["study-complexity", "--safe-masses",
                                                        "2", "--quiet"], 3,
         r"--safe-masses: each must be in \(0, 1\]"),
    Case("option-verify-shard", "option out of range", ["verify", "--shard", "3/2", "--out",
                                                        "{tmp}/v"], 3,
         r"--shard: need 0 ≤ i < N, got '3/2'"),
    Case("option-verify-threads", "option out of range", ["verify", "--threads", "-1", "--out",
                                                          "{tmp}/v"], 3,
         r"--threads must be ≥ 0"),
    Case("option-env-steps", "option out of range", ["env", "rollout", "PointGoal1", "--steps",
                                                     "0"], 3,
         r"--steps: 0 is not in \[1, 1e8\]"),
    Case("option-name", "unknown name", ["sample", "{query}", "--sampler", "bogus"], 3,
         r"--sampler: unknown truncated sampler 'bogus' \(known: tilting, exact-2d"),
    Case("option-estimator", "unknown name", ["prob", "{data}/cdf-cases/B1.json", "--estimator",
                                              "bogus"], 3,
         r"unknown estimator 'bogus' \(known: exact-1d, exact-2d, mc, genz, tilting"),
    Case("option-method", "unknown name", ["bounds", "{net}", "--lower", "0,0", "--upper", "1,1",
                                           "--method", "bogus"], 2,
         r"--method: bogus not in \{interval,deeppoly,deeppoly-lp\}"),
    Case("env-task", "unknown name", ["env", "rollout", "Bogus"], 3,
         r"unknown task 'Bogus'; valid tasks: CarButton1"),
    Case("verify-mutation", "unknown name", ["verify", "--mutate", "bogus", "--out", "{tmp}/v"],
         3, r"--mutate: unknown mutation 'bogus' \(known: child-probability-2pct"),
    # --- unknown subcommands and flags, missing arguments
    Case("unknown-subcommand", "unknown subcommand / flag", ["bogus"], 2,
         r"unknown subcommand 'bogus' \(known: bounds, demo, enumerate, env, eval"),
    Case("unknown-flag", "unknown subcommand / flag", ["eval", "{net}", "--input", "1,1",
                                                       "--bogus"], 2,
         r"The following argument was not expected: --bogus"),
    Case("missing-argument", "unknown subcommand / flag", ["prob"], 2,
         r"prob: a CASE\.json argument is required \(or --list\)"),
    Case("missing-option-value", "unknown subcommand / flag", ["eval", "{net}", "--input"], 2,
         r"--input: 1 required TEXT missing"),
    Case("extra-argument", "unknown subcommand / flag", ["mass", "{query}", "{query}"], 2,
         r"The following argument was not expected"),
    # --- outputs that cannot be written, study inputs that are not there
    Case("out-unwritable", "output not writable", ["study-complexity", "--dims", "2", "--depths",
                                                   "1", "--neurons", "4", "--networks", "1",
                                                   "--actions", "1", "--quantile-draws", "1000",
                                                   "--no-exact", "--no-enumeration", "--quiet",
                                                   "--out", "/proc/none/x.json"], 3,
         r"/proc/none/x\.json: cannot create the folder /proc/none"),
    Case("out-unwritable-env", "output not writable", ["env", "rollout", "PointGoal0", "--steps",
                                                       "2", "--out", "/proc/x.csv"], 3,
         r"--out: cannot write '/proc/x\.csv'"),
    Case("verify-source-dir", "file not there", ["verify", "--source-dir", "{tmp}/none", "--out",
                                                 "{tmp}/v"], 3,
         r"--source-dir: '.*none' has no datasets/ folder"),
    Case("verify-merge-empty", "file not there", ["verify", "--merge", "{tmp}/shards", "--out",
                                                  "{tmp}/v"], 3,
         r"--merge: no case file of tier quick, seed 20261213, mutation none under .*shards",
         dirs=["shards"]),
    Case("verify-merge-damaged", "malformed JSON", ["verify", "--merge", "{tmp}", "--out",
                                                    "{tmp}/v"], 3,
         r"case\.json: not valid JSON \(byte \d+\)", files={"case.json": '{"key": {'}),
]


def check(case, proc):
    """The list of what is wrong with one run (empty when it behaved)."""
    problems = []
    if proc.returncode != case.exit:
        problems.append(f"exit {proc.returncode}, expected {case.exit}")
    if proc.returncode < 0 or proc.returncode == 4:
        problems.append("crash or internal error")
    if case.exit != 0:
        if proc.stdout.strip():
            problems.append(f"stdout not empty: {proc.stdout[:200]!r}")
        if case.exit == 3 and not proc.stderr.startswith("constellation: error: "):
            problems.append("stderr does not start with 'constellation: error: '")
        if len(proc.stderr.strip().splitlines()) > 2:
            problems.append("more than one message on stderr")
        if not re.search(case.stderr, proc.stderr):
            problems.append(f"stderr does not match /{case.stderr}/")
    else:
        try:
            out = json.loads(proc.stdout)
        except json.JSONDecodeError as e:
            return problems + [f"stdout is not JSON: {e}"]
        for key, want in case.checks.items():
            got = out.get(key)
            if isinstance(want, tuple):
                if not isinstance(got, (int, float)) or not want[0] <= got <= want[1]:
                    problems.append(f"{key} = {got!r}, expected in [{want[0]}, {want[1]}]")
            elif got != want:
                problems.append(f"{key} = {got!r}, expected {want!r}")
    return problems


def message(case, proc, tmp):
    """The first stderr line (or the checked JSON fields), with the temporary folder elided."""
    if case.exit == 0:
        out = json.loads(proc.stdout)
        text = ", ".join(f'"{k}": {json.dumps(out.get(k))}' for k in case.checks)
    else:
        text = proc.stderr.strip().splitlines()[0].removeprefix("constellation: error: ")
    return text.replace(str(tmp) + "/", "").replace(str(REPO) + "/", "")


def markdown():
    cli = cli_path()
    rows = ["| class | command | case (test id) | exit | message after `constellation: error: ` "
            "(stderr), or the answer (stdout) |",
            "|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as d:
        for case in CASES:
            tmp = pathlib.Path(d) / case.id
            tmp.mkdir()
            proc = case.run(cli, tmp)
            cmd = case.args[0] if case.args[0] != "env" else "env rollout"
            msg = message(case, proc, tmp).replace("|", "\\|")
            rows.append(f"| {case.klass} | `{cmd}` | {case.id} | {proc.returncode} | `{msg}` |")
    return "\n".join(rows)


try:
    import pytest

    @pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
    def test_bad_input(case, tmp_path):
        cli = cli_path()
        assert cli.is_file(), f"{cli} does not exist: build it or set CONSTELLATION_CLI"
        proc = case.run(cli, tmp_path)
        problems = check(case, proc)
        assert not problems, "; ".join(problems) + f"\nstderr: {proc.stderr}"

    def test_classes_cover_the_table():
        # The README promises at least 15 classes, each tested; ids must be unique.
        assert len({c.klass for c in CASES}) >= 15
        assert len({c.id for c in CASES}) == len(CASES)
except ImportError:  # --markdown needs no pytest
    pass


if __name__ == "__main__":
    if sys.argv[1:] == ["--markdown"]:
        print(markdown())
    else:
        sys.exit("usage: bad_input.py --markdown  (the checks run under pytest)")
