"""How precisely does each imitation term fit the expert's low-level actions? (results/README.md, PEAR-IRL)

Offline, no RL and no environment: the low-level inputs [observation, achieved goal c steps later] of the
first 90 train demos of a file, normalised with their own statistics; a tanh-Gaussian actor (2x256)
trained by the project's BCTerm or GAILTerm alone on batches of expert rows; squared action error of the
deterministic action on the held-out last 10 demos. ``--norm-from RUN`` normalises with a hierarchical
run's low-level normaliser instead (its statistics include the online states, as in training). Usage:

    python diagnostics/il_precision.py data/pick_demos.h5 --c 7 --updates 3000 --batch 32 --gp 0 10 --beta1 0.9 0.5
    python diagnostics/il_precision.py data/pick_demos.h5 --norm-from runs/diag-pick-irl-prev-s0 --gp 0
"""

from __future__ import annotations

import argparse
import time
import types

import numpy as np
import torch

from pear.data.hdf5 import read_demos
from pear.learn.regularizers import BCTerm, GAILTerm
from pear.learn.relabel import DemoArrays
from pear.learn.run_folder import CHECKPOINT
from pear.learn.sac import Actor


def rows(demos: list[DemoArrays], c: int) -> tuple[np.ndarray, np.ndarray]:
    x, a = [], []
    for d in demos:
        n = len(d.actions)
        x += [np.concatenate([d.obs[t], d.ag[min(t + c, n)]]) for t in range(n)]
        a += list(d.actions)
    return np.asarray(x, np.float32), np.asarray(a, np.float32)


def fit(term_name: str, x: torch.Tensor, a: torch.Tensor, updates: int, batch: int, gp: float, seed: int,
        beta1: float = 0.9):
    """Train an actor with one IL term (``beta1``: Adam's, actor and discriminator); returns (actor, seconds)."""
    torch.manual_seed(seed)
    actor = Actor(x.shape[1], a.shape[1], (256, 256))
    opt = torch.optim.Adam(actor.parameters(), lr=1e-3, betas=(beta1, 0.999))
    term = (BCTerm(1.0) if term_name == "bc"
            else GAILTerm(x.shape[1], a.shape[1], (256, 256), 1.0, 1e-3, gp=gp, beta1=beta1))
    gen = torch.Generator().manual_seed(seed)
    t0 = time.perf_counter()
    for _ in range(updates):
        idx = torch.randint(len(x), (batch,), generator=gen)
        pi, _, pi_mean = actor(x[idx])
        ctx = types.SimpleNamespace(batch={"x": x[idx], "a": a[idx], "expert": torch.ones(batch)}, pi=pi,
                                    pi_mean=pi_mean)
        loss, _ = term.loss(ctx)
        for o in (opt, term.optimizer):
            if o is not None:
                o.zero_grad()
        loss.backward()
        for o in (opt, term.optimizer):
            if o is not None:
                o.step()
    return actor, time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("demos", help="HDF5 demo file")
    p.add_argument("--c", type=int, default=7, help="subgoal lookahead in steps (the env's c)")
    p.add_argument("--updates", type=int, default=3000, help="gradient steps per term")
    p.add_argument("--batch", type=int, default=32, help="expert rows per step (cpu preset: 32)")
    p.add_argument("--gp", type=float, nargs="*", default=[0.0, 10.0], help="GAIL gradient-penalty weights to try")
    p.add_argument("--beta1", type=float, nargs="*", default=[0.9, 0.5],
                   help="Adam beta1 values to try for GAIL's actor and discriminator (BC keeps 0.9)")
    p.add_argument("--norm-from", default="", help="run folder whose low-level normaliser to use (default: the "
                   "rows' own statistics)")
    p.add_argument("--seed", type=int, default=0, help="seed of the networks and batches")
    args = p.parse_args()
    torch.set_num_threads(1)
    demos = [DemoArrays.from_episode(e) for e in read_demos(args.demos, split="train") if e.success]
    (xtr, atr), (xte, ate) = rows(demos[:90], args.c), rows(demos[90:], args.c)
    mu, sd = xtr.mean(0), xtr.std(0) + 1e-2
    if args.norm_from:
        norm = torch.load(f"{args.norm_from}/{CHECKPOINT}", weights_only=False)["agent"]["levels"][-1]["norm"]
        mu, sd = norm["mean"].numpy(), norm["std"].numpy()
    xtr, xte = (np.clip((v - mu) / sd, -5, 5) for v in (xtr, xte))
    xtr, atr, xte, ate = map(torch.from_numpy, (xtr, atr, xte, ate))
    print(f"{len(xtr)} train rows, {len(xte)} held-out rows, action variance {ate.var(0).sum():.3f}")
    for name, gp, beta1 in [("bc", 0.0, 0.9)] + [("gail", g, b) for b in args.beta1 for g in args.gp]:
        actor, secs = fit(name, xtr, atr, args.updates, args.batch, gp, args.seed, beta1)
        mse = (actor.act(xte, True) - ate).square().sum(-1).mean().item()
        print(f"{name:5s} gp={gp:<5g} beta1={beta1:<4g} held-out squared error {mse:.4f}  ({secs:.0f} s)")


if __name__ == "__main__":
    main()
