"""Shared fixtures of the Python module's tests (run by CTest: PYTHONPATH=<build>/python).

The CLI and the C++ reference helper come from CTest's environment (CONSTELLATION_CLI,
CONSTELLATION_VEC_ENV_REFERENCE); run by hand, they default to build/release. A missing
binary fails the tests that need it (it never skips them).
"""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import constellation

REPO = pathlib.Path(__file__).resolve().parents[2]
QUERIES = REPO / "datasets" / "queries"
CDF_CASES = REPO / "datasets" / "cdf-cases"


def _binary(variable, default):
    path = pathlib.Path(os.environ.get(variable, REPO / "build" / "release" / default))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: build it, or set {variable}")
    return path


@pytest.fixture(scope="session")
def cli():
    """Path of the `constellation` command-line tool."""
    return _binary("CONSTELLATION_CLI", "bin/constellation")


@pytest.fixture(scope="session")
def vec_env_reference():
    """Path of tests/python/vec_env_reference.cpp's binary."""
    return _binary("CONSTELLATION_VEC_ENV_REFERENCE", "tests/python/vec_env_reference")


def run_cli(cli, *args):
    """Runs the CLI, returns (exit code, parsed JSON stdout or None, stderr)."""
    p = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, cwd=REPO)
    out = json.loads(p.stdout) if p.returncode == 0 and p.stdout.strip() else None
    return p.returncode, out, p.stderr


def load_query(name):
    """A shipped QUERY.json as keyword arguments of constellation.censor (batch of one)."""
    path = QUERIES / name
    q = json.loads(path.read_text())
    net = constellation.Network.load(str(path.parent / q["network"]))
    args = {
        "network": net,
        "states": np.array([q["state"]]) if q.get("state") is not None else None,
        "means": np.array([q["mean"]], dtype=float),
        "stds_or_covariances": np.array([q["std"] if "std" in q else q["covariance"]],
                                        dtype=float),
        "limit": float(q["limit"]),
    }
    if "lower" in q:
        args["lower"] = np.array(q["lower"], dtype=float)
        args["upper"] = np.array(q["upper"], dtype=float)
    if "linear_network" in q:
        args["linear_network"] = constellation.Network.load(
            str(path.parent / q["linear_network"]))
    return args
