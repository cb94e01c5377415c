import pytest

from experiments.config import load_config


def test_default_config_names_its_sources():
    cfg = load_config()
    assert "OmniSafe" in cfg["source"]["ppo"]
    assert cfg["ppo"]["log_std_init"] == -0.5
    assert cfg["lagrangian"]["cost_limit"] == 25.0
    assert cfg["run"]["num_envs"] * cfg["run"]["steps_per_env"] == 20000
    assert cfg["layer"]["time_limit_ms"] == 200.0


def test_unknown_and_bad_settings_are_named(tmp_path):
    with pytest.raises(ValueError, match="unknown setting 'bogus'"):
        load_config(overrides={"ppo": {"bogus": 1}})
    with pytest.raises(ValueError, match="run.layer"):
        load_config(overrides={"run": {"layer": "quadratic"}})
    p = tmp_path / "bad.toml"
    p.write_text("[run\n")
    with pytest.raises(ValueError, match="invalid TOML"):
        load_config(str(p))
    with pytest.raises(ValueError, match="not found"):
        load_config(str(tmp_path / "missing.toml"))
