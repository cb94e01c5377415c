"""pytest set-up for the experiments package: the repository root on sys.path, one torch
thread, and the `constellation` module from CONSTELLATION_PYTHONPATH (CTest sets it to the
module's build directory). Tests that need the module are marked `needs_module`; when CTest
runs them (CONSTELLATION_REQUIRE_MODULE=1) a missing module is a failure, not a skip."""
import os
import sys

import pytest
import torch

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, ROOT)
for p in reversed([x for x in os.environ.get("CONSTELLATION_PYTHONPATH", "").split(os.pathsep) if x]):
    sys.path.insert(0, p)
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def cx():
    try:
        import constellation
    except ImportError as e:
        if os.environ.get("CONSTELLATION_REQUIRE_MODULE") == "1":
            pytest.fail(f"the constellation module is required here but does not import: {e}")
        pytest.skip(f"constellation module not importable: {e}")
    return constellation
