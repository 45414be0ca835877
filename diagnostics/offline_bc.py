"""Can a demo file teach closed-loop control at all? Plain behaviour cloning, offline, then rollouts.

Fits an MLP (observation and goal, standardised -> action) to every transition of a demo file by mean
squared error, then rolls its deterministic output out on train and held-out test configurations. On the
first demo's configuration it also reports how far the rollout's state drifts from the first demo's
(max abs over the observation), which tells a policy that never saw a correction (its error compounds)
from one that did. No RL, no hierarchy: a check of the demos, independent of the trainer. Usage:

    python diagnostics/offline_bc.py data/kitchen_demos.h5 --env kitchen [--episodes 10] [--json out.json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

import pear.envs
from pear.data.hdf5 import read_demos
from pear.learn.sac import mlp


def fit(x: np.ndarray, y: np.ndarray, iters: int, hidden: int, seed: int) -> torch.nn.Module:
    """An MLP fit to y from standardised x by Adam on minibatches of 256."""
    torch.manual_seed(seed)
    net = mlp(x.shape[1], (hidden, hidden), y.shape[1])
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    xt, yt = torch.as_tensor(x, dtype=torch.float32), torch.as_tensor(y, dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(iters):
        idx = torch.randint(len(xt), (256,), generator=gen)
        loss = ((net(xt[idx]) - yt[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return net


def features(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The cloned policy's input: observation and goal, side by side (one row or a demo's rows)."""
    return np.concatenate([obs["observation"], obs["desired_goal"]], axis=-1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("demos", help="demo file (HDF5) to clone")
    ap.add_argument("--env", required=True, help="env name to roll out in (the demo file's env)")
    ap.add_argument("--episodes", type=int, default=10, help="held-out test configurations to roll out")
    ap.add_argument("--train-episodes", type=int, default=1, help="train configurations to roll out (the demos' own)")
    ap.add_argument("--iters", type=int, default=20000, help="Adam steps of the fit")
    ap.add_argument("--hidden", type=int, default=256, help="width of the MLP's two hidden layers")
    ap.add_argument("--seed", type=int, default=0, help="seed of the fit")
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args()
    torch.set_num_threads(1)

    demos = read_demos(args.demos)
    x = np.concatenate([features(d.obs) for d in demos])
    y = np.concatenate([d.actions for d in demos])
    mu, sd = x.mean(0), x.std(0) + 1e-3
    net = fit((x - mu) / sd, y, args.iters, args.hidden, args.seed)
    mse = float(((net(torch.as_tensor((x - mu) / sd, dtype=torch.float32)).detach().numpy() - y) ** 2).mean())

    env = pear.envs.make(args.env)
    horizon = env.unwrapped.horizon

    def act(obs: dict[str, np.ndarray]) -> np.ndarray:
        return net(torch.as_tensor((features(obs) - mu) / sd, dtype=torch.float32)).detach().numpy().clip(-1.0, 1.0)

    out = {"demos": args.demos, "env": args.env, "n_demos": len(demos), "noisy_demos": sum(d.noisy for d in demos),
           "fit_mse": mse, "action_mean_abs": float(np.abs(y).mean())}
    first = next(d for d in demos if d.split == "train")
    train_indices = [d.config_index for d in demos if d.split == "train"][:args.train_episodes]
    for split, indices in (("train", train_indices), ("test", range(args.episodes))):
        wins, drift, n = 0, {}, len(indices)
        for k, i in enumerate(indices):
            obs, _ = env.reset(options={"split": split, "index": i})
            for t in range(horizon):
                if split == "train" and k == 0 and t in (10, 40, 100) and t < len(first):
                    drift[str(t)] = float(np.abs(obs["observation"] - first.obs["observation"][t]).max())
                obs, _, _, truncated, info = env.step(act(obs))
                if info["is_success"]:
                    wins += 1
                    break
                if truncated:
                    break
        out[split] = {"success": wins / max(n, 1), "episodes": n}
        if drift:
            out[split]["drift_from_demo0"] = drift
    print(json.dumps(out, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
