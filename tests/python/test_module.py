"""The module as a whole: it imports from the build tree, documents every function and
class, lists its names, and translates bad input into ValueError."""
import inspect

import pytest

import constellation


def test_imported_from_the_build_tree():
    assert constellation.__file__.endswith(".so")
    assert constellation.__version__ == constellation.build_info()["version"]
    info = constellation.build_info()
    assert set(info) == {"version", "git_sha", "compiler", "build_type", "openmp_threads"}
    assert info["openmp_threads"] >= 1


def _public():
    for name, obj in vars(constellation).items():
        if name.startswith("_"):
            continue
        if callable(obj):
            yield name, obj


def test_every_function_and_class_has_a_docstring():
    names = []
    for name, obj in _public():
        names.append(name)
        assert obj.__doc__ and len(obj.__doc__.strip()) > 20, name
        if inspect.isclass(obj):
            for member, value in vars(obj).items():
                if member.startswith("_") and member not in ("__init__", "__call__"):
                    continue
                doc = getattr(value, "__doc__", None)
                assert doc and doc.strip(), f"{name}.{member}"
    for expected in ("Network", "censor", "linear_layer", "prob", "VecEnv", "task_names",
                     "mode_names", "default_mode", "estimator_names", "projection_names"):
        assert expected in names


def test_name_lists():
    assert constellation.default_mode() in constellation.mode_names()
    assert {"walk", "exact", "rejection", "linear"} <= set(constellation.mode_names())
    assert {"exact-1d", "exact-2d", "mc", "genz", "tilting"} <= set(
        constellation.estimator_names())
    assert set(constellation.estimator_descriptions()) == set(constellation.estimator_names())
    assert constellation.projection_names() == ["largest-multiplier", "qp"]
    assert constellation.source_names[:3] == ("safe-node", "leaf", "opportunistic")
    assert constellation.outcome_names == ("action", "no-safe-action", "budget")


def test_invalid_input_is_a_value_error():
    # InvalidInput thrown deep in the C++ library (a missing network file) arrives as ValueError.
    with pytest.raises(ValueError, match="does-not-exist.json"):
        constellation.Network.load("does-not-exist.json")
