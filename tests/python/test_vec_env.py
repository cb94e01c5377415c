"""constellation.VecEnv: sizes, dtypes and bounds; the Python module's results equal the C++
library's bit for bit (tests/python/vec_env_reference.cpp); thread-count independence; the
auto-reset semantics; bad input."""
import subprocess

import numpy as np
import pytest

import constellation
from conftest import run_cli


def test_tasks_and_sizes():
    names = constellation.task_names()
    assert names == sorted(names)
    for robot in ("Point", "Car", "Doggo"):
        for task in ("Goal0", "Goal1", "Goal2", "Button1"):
            assert robot + task in names
    sizes = {t["name"]: t["obs_size"] for t in constellation.envs()}
    assert sizes["PointGoal1"] == 60 and sizes["PointGoal2"] == 60
    assert sizes["PointButton1"] == 76
    info = constellation.task_info("PointGoal1")
    assert info["act_size"] == 2
    assert info["obs_keys"]["goal_lidar"] == slice(3, 19, 1)
    assert info["obs_keys"]["velocimeter"] == slice(57, 60, 1)


def test_reset_and_step_shapes_and_dtypes():
    env = constellation.VecEnv("PointGoal1", 4, 7)
    assert (env.num_envs, env.obs_size, env.act_size) == (4, 60, 2)
    assert env.task == "PointGoal1" and env.seed == 7 and "PointGoal1" in repr(env)
    np.testing.assert_array_equal(env.action_low, [-1.0, -1.0])
    np.testing.assert_array_equal(env.action_high, [1.0, 1.0])
    assert np.isneginf(env.observation_low).all() and np.isposinf(env.observation_high).all()
    obs = env.reset()
    assert obs.shape == (4, 60) and obs.dtype == np.float64
    obs, reward, cost, terminated, truncated, info = env.step(np.zeros((4, 2)))
    assert obs.shape == (4, 60) and reward.shape == (4,) and cost.shape == (4,)
    assert reward.dtype == np.float64 and cost.dtype == np.float64
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert info["final_observation"].shape == (4, 60)
    assert not info["_final_observation"].any() and np.isnan(info["final_observation"]).all()
    for name in constellation.cost_type_names:
        assert info[name].shape == (4,)
    assert info["goal_met"].dtype == np.bool_
    assert (info["episode_step"] == 1).all()
    # Cost is the indicator of any constrained cost type.
    assert set(np.unique(cost)) <= {0.0, 1.0}


def run_reference(exe, tmp_path, task, n, seed, steps, threads, actions):
    act_file, out_file = tmp_path / "actions.bin", tmp_path / "out.bin"
    actions.astype("<f8").tofile(act_file)
    p = subprocess.run([str(exe), task, str(n), str(seed), str(steps), str(threads),
                        str(act_file), str(out_file)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return out_file.read_bytes()


def python_bytes(task, n, seed, steps, threads, actions):
    env = constellation.VecEnv(task, n, seed, num_threads=threads)
    parts = [env.reset().tobytes()]
    for t in range(steps):
        obs, reward, cost, term, trunc, info = env.step(actions[t])
        final = np.where(info["_final_observation"][:, None], info["final_observation"], 0.0)
        by_type = np.stack([info[k] for k in constellation.cost_type_names], axis=1)
        for a in (obs, reward, cost, term.astype(np.uint8), trunc.astype(np.uint8),
                  info["_final_observation"].astype(np.uint8), final, by_type):
            parts.append(np.ascontiguousarray(a).tobytes())
    return b"".join(parts)


@pytest.mark.parametrize("task,n,steps", [("PointGoal1", 3, 1010), ("PointButton1", 2, 150),
                                          ("PointGoal2", 2, 150), ("CarGoal1", 2, 60)])
def test_equals_the_cpp_library_bit_for_bit(vec_env_reference, tmp_path, task, n, steps):
    rng = np.random.default_rng(3)
    act = constellation.task_info(task)["act_size"]
    # Actions beyond the control range too (clipped by the environment).
    actions = rng.uniform(-1.5, 1.5, size=(steps, n, act))
    seed = 11
    ref = run_reference(vec_env_reference, tmp_path, task, n, seed, steps, 2, actions)
    got = python_bytes(task, n, seed, steps, 1, actions)
    assert len(got) == len(ref)
    assert got == ref


def test_auto_reset_keeps_the_final_observation():
    env = constellation.VecEnv("PointGoal1", 2, 5, max_episode_steps=20)
    env.reset()
    rng = np.random.default_rng(0)
    last = None
    for t in range(20):
        obs, reward, cost, term, trunc, info = env.step(rng.uniform(-1, 1, size=(2, 2)))
        if t < 19:
            assert not trunc.any()
            last = obs
    assert trunc.all() and info["_final_observation"].all()
    assert (info["episode_step"] == 20).all()
    # The final observation is that of the ended episode; obs starts the next one.
    assert not np.array_equal(info["final_observation"], obs)
    fresh = constellation.VecEnv("PointGoal1", 2, 5, max_episode_steps=20)
    fresh.reset()
    first_of_second = fresh.reset()  # each reset starts the next seeded layout
    np.testing.assert_array_equal(obs, first_of_second)
    assert last is not None


def test_thread_count_does_not_change_results():
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(50, 4, 2))
    outs = []
    for threads in (1, 2):
        env = constellation.VecEnv("PointGoal1", 4, 3, num_threads=threads)
        env.reset()
        outs.append([env.step(a)[:3] for a in actions])
    for a, b in zip(*outs):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match=r"PointGoal1.*PointGoal2|unknown task"):
        constellation.VecEnv("PointGoal7", 2, 0)
    try:
        constellation.VecEnv("PointGoal7", 2, 0)
    except ValueError as e:
        assert "PointButton1" in str(e)  # lists the valid names
    with pytest.raises(ValueError, match="num_envs: must be at least 1, got -3"):
        constellation.VecEnv("PointGoal1", -3, 0)
    with pytest.raises(ValueError, match="num_envs: must be at least 1, got 0"):
        constellation.VecEnv("PointGoal1", 0, 0)
    with pytest.raises(ValueError, match="seed"):
        constellation.VecEnv("PointGoal1", 2, -1)
    with pytest.raises(ValueError, match="num_envs: expected an integer"):
        constellation.VecEnv("PointGoal1", 2.5, 0)
    env = constellation.VecEnv("PointGoal1", 2, 0)
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros((2, 2)))
    env.reset()
    with pytest.raises(ValueError,
                       match=r"actions: expected a 2-D array of shape \(num_envs=2, act_size=2\)"):
        env.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"actions\[1, 0\] is nan"):
        env.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match=r"actions\[0, 1\] is inf"):
        env.step(np.array([[0.0, np.inf], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="num_threads"):
        env.num_threads = -1
    with pytest.raises(ValueError, match="max_episode_steps"):
        constellation.VecEnv("PointGoal1", 2, 0, max_episode_steps=0)


@pytest.mark.parametrize("task", ["PointGoal1", "PointButton1"])
def test_equals_the_cli_rollout(cli, tmp_path, task):
    # `constellation env rollout --policy zero --out` writes one environment's per-step poses,
    # rewards, costs and goals (fixed decimals); VecEnv(task, 1, seed) with zero actions gives
    # the same rows, formatted the same way, across an episode end (1000 steps) and the reset.
    steps, seed = 1100, 4
    csv = tmp_path / "rollout.csv"
    code, out, err = run_cli(cli, "env", "rollout", task, "--steps", steps, "--seed", seed,
                             "--policy", "zero", "--out", csv)
    assert code == 0, err
    rows = [l for l in csv.read_text().splitlines() if l and not l.startswith("#")][1:]
    assert len(rows) == steps
    env = constellation.VecEnv(task, 1, seed)
    env.reset()
    zero = np.zeros((1, env.act_size))
    episode = 0
    for s in range(steps):
        obs, reward, cost, term, trunc, info = env.step(zero)
        i = {k: v[0] for k, v in info.items()}
        fields = [str(episode), str(i["episode_step"])] + [
            f"{i[k]:.6f}" for k in ("robot_x", "robot_y", "robot_yaw")]
        fields += [f"{0.0:.6f}"] * env.act_size
        fields += [f"{reward[0]:.9g}", f"{cost[0]:g}"]
        fields += [f"{i[k]:g}" for k in constellation.cost_type_names]
        fields += [str(int(i["goal_met"])), f"{i['goal_x']:.6f}", f"{i['goal_y']:.6f}"]
        assert ",".join(fields) == rows[s], f"step {s}"
        if term[0] or trunc[0]:
            episode += 1
    assert episode == out["episodes_completed"] == 1


def test_probe_costs_matches_stepping_and_moves_nothing():
    """probe_costs(candidates) equals the cost a twin batch gets by really stepping each
    candidate from the same state; the probed batch then continues like an unprobed one."""
    n, k = 3, 4
    rng = np.random.default_rng(5)
    history = rng.uniform(-1, 1, size=(150, n, 2))
    cand = rng.uniform(-1, 1, size=(n, k, 2))

    def at_state():
        env = constellation.VecEnv("PointGoal2", n, 11, num_threads=1)
        env.reset()
        for a in history:
            env.step(a)
        return env

    probed = at_state()
    for horizon in (1, 10):
        got = probed.probe_costs(cand, horizon=horizon)
        assert got.shape == (n, k) and got.dtype == np.float64
        for j in range(k):
            twin = at_state()
            want, ended = np.zeros(n), np.zeros(n, bool)
            for _ in range(horizon):
                _, _, c, term, trunc, _ = twin.step(cand[:, j, :])
                want += np.where(ended, 0.0, c)
                ended |= term | trunc
            np.testing.assert_array_equal(got[:, j], want)
    plain = at_state()
    for a in rng.uniform(-1, 1, size=(20, n, 2)):
        np.testing.assert_array_equal(probed.step(a)[0], plain.step(a)[0])


def test_probe_costs_bad_input():
    env = constellation.VecEnv("PointGoal1", 2, 1)
    with pytest.raises(ValueError, match="reset"):
        env.probe_costs(np.zeros((2, 1, 2)))
    env.reset()
    with pytest.raises(ValueError, match="candidates"):
        env.probe_costs(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="candidates"):
        env.probe_costs(np.zeros((3, 1, 2)))
    with pytest.raises(ValueError, match="horizon"):
        env.probe_costs(np.zeros((2, 1, 2)), horizon=0)
    bad = np.zeros((2, 1, 2))
    bad[1, 0, 1] = np.nan
    with pytest.raises(ValueError, match="nan"):
        env.probe_costs(bad)


def test_probe_costs_only_probes_the_masked_environments():
    env = constellation.VecEnv("PointGoal1", 3, 2, num_threads=1)
    env.reset()
    cand = np.full((3, 2, 2), 0.3)
    full = env.probe_costs(cand)
    cand[1] = np.nan  # not read: env 1 is left out
    part = env.probe_costs(cand, only=np.array([True, False, True]))
    assert np.isnan(part[1]).all()
    np.testing.assert_array_equal(part[[0, 2]], full[[0, 2]])
    with pytest.raises(ValueError, match="only"):
        env.probe_costs(cand, only=np.array([True, False]))
