"""The oracle layer (a perfect cost model from simulator branches): its accounting, and the
property that makes it an oracle: a step it lets through costs only when no candidate was
costless."""
import numpy as np
import pytest

from experiments.oracle_layer import candidate_grid, choose_costless, main, rollout


class Forward:
    """Full throttle with a slight turn: drives into hazards of random layouts."""

    def __call__(self, obs):
        n = obs.shape[0]
        return np.tile([1.0, 0.15], (n, 1)), np.full((n, 2), -1.0)


def test_grid_and_the_censored_choice():
    g = candidate_grid(np.array([-1.0, -1.0]), np.array([1.0, 1.0]), 3, 0)
    assert g.shape == (9, 2) and {tuple(r) for r in g} >= {(-1.0, -1.0), (0.0, 0.0), (1.0, 1.0)}
    u = candidate_grid(-np.ones(12), np.ones(12), 4, 7)
    assert u.shape == (16, 12) and (np.abs(u) <= 1).all()
    costless = np.array([False, True, False, False, True, False, False, False, False])
    picks = [choose_costless(g, costless, np.zeros(2), np.full(2, -0.5), x)
             for x in np.linspace(0, 1, 101)]
    assert set(picks) == {1, 4}  # only costless points, both reachable
    # density ∝ N(·; 0, e^-1): (0, 0) outweighs (-1, 0) by exp(0.5 e) ≈ 3.9
    share = picks.count(4) / len(picks)
    assert 0.7 < share < 0.9


def test_oracle_steps_cost_only_where_no_candidate_was_costless(cx):
    common = dict(task="PointGoal1", n=6, steps=250, seed=3, grid_g=5, threads=1)
    none = rollout(cx, Forward(), horizon=None, count_avoidable=True, **common)
    assert none["cost_total"] > 0  # the scripted policy meets hazards
    assert none["costly_draws"] == none["cost_total"]  # the probe of the draw is the step
    h1 = rollout(cx, Forward(), horizon=1, **common)
    # horizon 1: a replaced draw gets a costless action, a kept one was costless: every cost
    # is a no-safe step, and every no-safe step costs
    assert h1["cost_total"] == h1["no_safe_steps"]
    h8 = rollout(cx, Forward(), horizon=8, **common)
    assert h8["cost_total"] <= h8["no_safe_steps"]
    assert h8["censored_steps"] > 0
    assert h8["cost_total"] < none["cost_total"]


def test_bad_arguments(capsys):
    with pytest.raises(SystemExit):
        main(["--policy", "initial", "--envs", "0"])
    assert "--envs must be at least 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--checkpoint", "/nonexistent/checkpoint.pt"])
    assert "no such file" in capsys.readouterr().err
