"""Learning benchmarks (`pear bench update`, `pear bench relabel`): ratios measured in the same run, medians.

- :func:`bench_update`: gradient updates per second of :class:`pear.learn.sac.SAC` against Stable-Baselines3's
  ``SAC.train()`` with the same input size, network widths, batch, fixed temperature and threads. Both
  sample their own replay buffers filled with the same random data; repeats are interleaved.
- :func:`bench_relabel`: one D_g re-population over the demos with the lockstep batched relabeler
  (one critic call per round over all demos), the per-(demo, start index) batched one, and the naive
  per-candidate loop, all on the same critic; also checks that the three choose the same subgoals.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from pear.errors import UsageError


def _median_rate(times: list[float], n: int) -> float:
    return float(n / np.median(times))


def bench_update(obs_dim: int = 40, act_dim: int = 4, hidden: tuple[int, ...] = (256, 256), batch: int = 256,
                 updates: int = 100, repeats: int = 5, threads: int = 1, bf16: bool | None = None,
                 seed: int = 0, device: str = "cpu") -> dict[str, Any]:
    """Updates/s of our SAC in fp32, and with bf16 autocast (None: where the device has native bf16, as the
    cpu preset decides), vs SB3 SAC.train(), same sizes, both on ``device``."""
    try:
        import gymnasium as gym
        from stable_baselines3 import SAC as SB3SAC
        from stable_baselines3.common.logger import configure
    except ImportError as exc:
        raise UsageError("pear bench update needs stable-baselines3 (pip install 'pear-hrl[bench]')") from exc
    from pear.learn.device import bf16_native, describe, resolve_device
    from pear.learn.sac import SAC, SACConfig

    dev = resolve_device(device)
    if bf16 is None:
        bf16 = bf16_native(dev)
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    size = 20_000
    obs = rng.standard_normal((size, obs_dim)).astype(np.float32)
    nxt = rng.standard_normal((size, obs_dim)).astype(np.float32)
    act = rng.uniform(-1, 1, (size, act_dim)).astype(np.float32)
    rew = -(rng.random(size) < 0.9).astype(np.float32)

    class _Box(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (act_dim,), np.float32)

    sb3 = SB3SAC("MlpPolicy", _Box(), learning_rate=1e-3, buffer_size=size, learning_starts=0, batch_size=batch,
                 tau=0.05, gamma=0.98, ent_coef=0.05, policy_kwargs={"net_arch": list(hidden)}, device=dev,
                 seed=seed)
    sb3.set_logger(configure(None, [""]))
    rb = sb3.replay_buffer
    rb.observations[:, 0], rb.next_observations[:, 0], rb.actions[:, 0] = obs, nxt, act
    rb.rewards[:, 0], rb.dones[:, 0], rb.full, rb.pos = rew, 0.0, True, 0

    def ours(use_bf16: bool):
        cfg = SACConfig(hidden=tuple(hidden), lr=1e-3, gamma=0.98, tau=0.05, alpha=0.05, clip_target=False,
                        bf16=use_bf16)
        sac = SAC(obs_dim, act_dim, cfg, dev)
        data = {"x": obs, "x2": nxt, "a": act, "r": rew, "mask": np.ones(size, np.float32)}

        def run(n: int) -> None:
            for _ in range(n):  # as the agents do: rows gathered on the CPU, one transfer per batch
                idx = rng.integers(size, size=batch)
                sac.update({k: torch.from_numpy(v[idx]).to(dev, non_blocking=True) for k, v in data.items()})
            if dev.type == "cuda":
                torch.cuda.synchronize(dev)
        return run

    runners = {"pear": ours(False), "sb3": lambda n: sb3.train(gradient_steps=n, batch_size=batch)}
    if bf16:
        runners["pear_bf16"] = ours(True)
    for fn in runners.values():  # warm-up (allocator, oneDNN kernels)
        fn(5)
    times: dict[str, list[float]] = {k: [] for k in runners}
    for _ in range(repeats):
        for name, fn in runners.items():
            t0 = time.perf_counter()
            fn(updates)
            times[name].append(time.perf_counter() - t0)
    rates = {k: _median_rate(v, updates) for k, v in times.items()}
    out: dict[str, Any] = {"obs_dim": obs_dim, "act_dim": act_dim, "hidden": list(hidden), "batch": batch,
                           "threads": threads, "updates": updates, "repeats": repeats,
                           "pear_updates_per_s": rates["pear"], "sb3_updates_per_s": rates["sb3"],
                           "ratio": rates["pear"] / rates["sb3"], "device": describe(dev),
                           "preset_bf16": bf16_native(dev)}
    if bf16:
        out["pear_bf16_updates_per_s"] = rates["pear_bf16"]
        out["ratio_bf16"] = rates["pear_bf16"] / rates["sb3"]
    return out


def bench_relabel(env: str, demos_path: str, algo: str = "pear-irl", preset: str = "cpu", n_demos: int = 100,
                  repeats: int = 3, threads: int = 1, sets: dict[str, Any] | None = None) -> dict[str, Any]:
    """Seconds per re-population of D_g by the adaptive relabeler (whatever cut the preset gives ``algo``):
    lockstep batched vs per-(demo, init) vs per-candidate loop."""
    import pear.envs
    from pear.learn.agents import EnvSpec, HierarchicalAgent
    from pear.learn.presets import resolve
    from pear.learn.trainer import check_demo_shapes, demo_env_kwargs, load_demos

    torch.set_num_threads(threads)
    cfg = resolve(algo, env, preset, {"demos": demos_path, "n_demos": n_demos, "relabel": "adaptive", **(sets or {})})
    if cfg.structure.levels != 2 or cfg.relabel.mode != "adaptive":
        raise UsageError(f"{algo} does not use adaptive relabeling")
    demos = load_demos(cfg)
    torch.manual_seed(0)
    env_ = pear.envs.make(cfg.env, **demo_env_kwargs(cfg))
    check_demo_shapes(env_, demos, cfg)
    spec = EnvSpec.from_env(env_, demos, cfg.structure.c, cfg.structure.subgoal_space)
    agent = HierarchicalAgent(cfg, spec, demos, np.random.default_rng(0))
    modes = ("lockstep", "per_demo", "per_candidate")
    times: dict[str, list[float]] = {m: [] for m in modes}
    results: dict[str, list[list[int]]] = {}
    for _ in range(repeats):
        for mode in modes:
            t0 = time.perf_counter()
            results[mode] = agent.segments(mode).subgoals
            times[mode].append(time.perf_counter() - t0)
    med = {m: float(np.median(v)) for m, v in times.items()}
    agree = {m: float(np.mean([a == b for a, b in zip(results[m], results["per_candidate"])])) for m in modes[:2]}
    seg = np.concatenate([np.diff([0, *s]) for s in results["lockstep"]])
    return {"env": env, "demos": len(demos), "max_window": agent.window_cap(), "q_thresh": agent.threshold(),
            "normalize": cfg.relabel.normalize, "mean_segment": float(seg.mean()),
            "seconds_lockstep": med["lockstep"], "seconds_per_demo": med["per_demo"],
            "seconds_per_candidate": med["per_candidate"],
            "ratio": med["per_candidate"] / med["lockstep"], "ratio_per_demo": med["per_candidate"] / med["per_demo"],
            "same_subgoals_lockstep": agree["lockstep"], "same_subgoals_per_demo": agree["per_demo"],
            "repeats": repeats, "threads": threads}
