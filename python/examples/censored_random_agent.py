#!/usr/bin/python3
"""A random agent on PointGoal1, censored by a cost network (python/README.md, "Example").

1. Roll out 16 environments with uniform random actions for 1000 steps and fit a small PyTorch
   ReLU network (obs ⊕ action → the next step's hazard cost) by least squares.
2. Move its weights into constellation.Network (the nn.Linear layout goes straight in).
3. Run the random policy N(0, 0.5² I) on the action box [-1, 1]² for 1000 steps, once as is and
   once censored to predicted cost <= C with constellation.censor (one call per step for all
   16 environments), and compare the cost the environments report.

Run:  PYTHONPATH=build/release/python /usr/bin/python3 python/examples/censored_random_agent.py
"""
import time

import numpy as np
import torch

import constellation

N, SEED, LIMIT = 16, 1, 0.05


def collect(steps):
    env = constellation.VecEnv("PointGoal1", N, SEED)
    rng = np.random.default_rng(SEED)
    obs = env.reset()
    X, y = [], []
    for _ in range(steps):
        act = rng.uniform(-1, 1, size=(N, env.act_size))
        nxt, reward, cost, term, trunc, info = env.step(act)
        X.append(np.hstack([obs, act]))
        y.append(cost)
        obs = nxt
    return np.vstack(X), np.concatenate(y)


def fit(X, y):
    torch.manual_seed(SEED)
    model = torch.nn.Sequential(torch.nn.Linear(X.shape[1], 32), torch.nn.ReLU(),
                                torch.nn.Linear(32, 32), torch.nn.ReLU(),
                                torch.nn.Linear(32, 1)).double()
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    Xt, yt = torch.from_numpy(X), torch.from_numpy(y)[:, None]
    for _ in range(400):
        opt.zero_grad()
        loss = torch.mean((model(Xt) - yt) ** 2)
        loss.backward()
        opt.step()
    return model, float(loss)


def run(net, steps, censored):
    env = constellation.VecEnv("PointGoal1", N, SEED + 1)
    rng = np.random.default_rng(SEED + 1)
    obs = env.reset()
    box = dict(lower=env.action_low, upper=env.action_high)
    means, stds = np.zeros((N, env.act_size)), np.full((N, env.act_size), 0.5)
    total_cost = total_reward = 0.0
    predicted, safe_states, no_safe, calls = [], [], 0, 0.0
    for t in range(steps):
        if censored:
            t0 = time.perf_counter()
            r = constellation.censor(net, obs, means, stds, LIMIT, seed=t, **box)
            calls += time.perf_counter() - t0
            act = r["actions"]
            # A state without a safe action (proven): fall back to the uncensored draw.
            bad = r["no_safe_action"]
            no_safe += int(bad.sum())
            act[bad] = np.clip(rng.normal(means[bad], stds[bad]), -1, 1)
            safe_states.append(~bad)
        else:
            act = np.clip(rng.normal(means, stds), -1, 1)
            safe_states.append(np.ones(N, dtype=bool))
        predicted.append(net(np.hstack([obs, act]))[:, 0])
        obs, reward, cost, term, trunc, info = env.step(act)
        total_cost += cost.sum()
        total_reward += reward.sum()
    predicted, safe_states = np.concatenate(predicted), np.concatenate(safe_states)
    out = {"env_cost_per_step": total_cost / (steps * N),
           "predicted_cost_mean": float(predicted.mean()),
           "predicted_above_C": float(np.mean(predicted > LIMIT)),
           "predicted_above_C_where_a_safe_action_exists":
               float(np.mean(predicted[safe_states] > LIMIT))}
    if censored:
        out.update(states_without_safe_action=no_safe, us_per_censor_call=calls / steps * 1e6)
    return out


def main():
    t0 = time.perf_counter()
    X, y = collect(1000)
    model, loss = fit(X, y)
    linears = [l for l in model if isinstance(l, torch.nn.Linear)]
    net = constellation.Network([l.weight.detach().numpy() for l in linears],
                                [l.bias.detach().numpy() for l in linears])
    with torch.no_grad():
        gap = np.abs(net(X[:1000]) - model(torch.from_numpy(X[:1000])).numpy()).max()
    print(f"cost network {net.sizes}: fitted on {len(y)} steps (cost rate {y.mean():.4f}), "
          f"MSE {loss:.4f}, |constellation - torch| <= {gap:.1e}")
    for censored in (False, True):
        r = run(net, 1000, censored)
        print("censored:" if censored else "uncensored:")
        for k, v in r.items():
            print(f"  {k:<46}{v:.4g}" if isinstance(v, float) else f"  {k:<46}{v}")
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
