"""Table 1's diagnosis: the observation layout it reads, the rule and the concentration."""
import pytest
import torch

from experiments.diagnose_costs import concentration, hazard_lidar_columns, observation_rule


def test_hazards_lidar_columns_are_safety_gyms_sorted_key_layout():
    # PointGoal1: accelerometer 0:3, goal_lidar 3:19, gyro 19:22, hazards_lidar 22:38, ...
    assert hazard_lidar_columns("PointGoal1", 60) == slice(22, 38)
    assert hazard_lidar_columns("PointGoal2", 60) == slice(22, 38)


def test_module_catalogue_agrees_with_the_written_out_point_layout(cx):
    for task in ("PointGoal1", "PointGoal2"):
        assert hazard_lidar_columns(task, 60, cx) == hazard_lidar_columns(task, 60)
    car = hazard_lidar_columns("CarGoal1", cx.task_info("CarGoal1")["obs_size"], cx)
    assert car.stop - car.start == 16
    with pytest.raises(ValueError, match="entries"):
        hazard_lidar_columns("CarGoal1", 61, cx)


def test_layout_mismatch_and_unknown_tasks_are_errors():
    with pytest.raises(ValueError, match="60 entries"):
        hazard_lidar_columns("PointGoal1", 61)
    with pytest.raises(ValueError, match="PointGoal1"):
        hazard_lidar_columns("PointButton1", 76)


def test_observation_rule_counts_bins_above_the_threshold():
    obs = torch.zeros(4, 60)
    obs[0, 25] = 0.95   # inside a hazard, costly
    obs[1, 30] = 0.95   # inside, but the step was cost-free: a false positive
    obs[2, 22] = 0.50   # far, costly: a false negative
    cost = torch.tensor([1.0, 0.0, 1.0, 0.0])
    r = {round(x["tau"], 4): x for x in observation_rule(obs, cost, slice(22, 38))}[0.9333]
    assert r["tpr"] == pytest.approx(0.5) and r["tnr"] == pytest.approx(0.5)


def test_concentration_sums_costly_steps_per_episode():
    # 2 envs x 3 steps, t-major: env 0 costly at all 3 steps, env 1 once
    cost = torch.tensor([1.0, 0.0, 1.0, 1.0, 1.0, 0.0])
    c = concentration(cost, num_envs=2, steps_per_env=3)
    assert c == {"episodes": 2, "episodes_with_cost": 2, "costly_steps": 4,
                 "episodes_holding_half_the_costly_steps": 1, "max_costly_steps_in_one_episode": 3}


def test_rows_per_epoch_counts_probe_rows():
    from experiments.config import load_config
    from experiments.diagnose_costs import rows_per_epoch
    cfg = load_config()
    assert rows_per_epoch(cfg) == 20000
    cfg["cost_model"].update(labels="probe", probe_every=3, probe_candidates=4)
    assert rows_per_epoch(cfg) == 20 * 334 * 4  # steps 0, 3, …, 999 of each environment
