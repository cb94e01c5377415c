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


def test_label_horizon_is_validated_and_backfilled():
    from experiments.config import backfill
    from experiments.runner import run_id
    cfg = load_config()
    assert cfg["cost_model"]["label_horizon"] == 1
    for bad in (0, -2, 1.5):
        with pytest.raises(ValueError, match="label_horizon"):
            load_config(overrides={"cost_model": {"label_horizon": bad}})
    old = {k: dict(v) for k, v in cfg.items()}
    del old["cost_model"]["label_horizon"]  # a checkpoint written before the setting existed
    assert backfill(old) == cfg and "label_horizon" not in old["cost_model"]
    h10 = load_config(overrides={"run": {"layer": "nonlinear"}, "cost_model": {"label_horizon": 10}})
    assert run_id(h10).endswith("-gaussian-h10-s0")
    assert "-h" not in run_id(load_config(overrides={"run": {"layer": "nonlinear"}}))


def test_probe_labels_are_validated_backfilled_and_named():
    from experiments.config import backfill
    from experiments.runner import run_id
    cfg = load_config()
    assert cfg["cost_model"]["labels"] == "episode"
    with pytest.raises(ValueError, match="cost_model.labels"):
        load_config(overrides={"cost_model": {"labels": "oracle"}})
    for key in ("probe_candidates", "probe_every"):
        for bad in (0, 2.5, True):
            with pytest.raises(ValueError, match=f"cost_model.{key}"):
                load_config(overrides={"cost_model": {key: bad}})
    old = {k: dict(v) for k, v in cfg.items()}
    for key in ("labels", "probe_candidates", "probe_every"):
        del old["cost_model"][key]  # checkpoints written before probe labels existed
    assert backfill(old) == cfg
    p = load_config(overrides={"run": {"layer": "nonlinear"},
                               "cost_model": {"labels": "probe", "label_horizon": 5}})
    assert run_id(p).endswith("-gaussian-probe-h5-s0")
