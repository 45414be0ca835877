"""Expert rollouts into crash-safe demo files (`pear collect`)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

import pear.envs
from pear.data.hdf5 import OBS_KEYS, DemoWriter, Episode
from pear.errors import Interrupted, UsageError
from pear.splits import SPLIT_SIZE, SPLITS
from pear.experts import Expert, make_expert


def rollout(env: Any, expert: Expert, *, split: str, index: int, seed: int,
            noise: tuple[np.random.Generator, float] | None = None) -> Episode:
    """Run one expert episode from configuration (split, index) and record everything for replay; with
    ``noise`` (generator, std), Gaussian noise is added to every expert action (clipped to the action
    space): a sub-optimal demonstration, recorded as executed."""
    obs, _ = env.reset(seed=seed, options={"split": split, "index": index})
    expert.reset(env, obs)
    rows: dict[str, list] = {k: [] for k in ("actions", "rewards", "successes", "states")}
    obs_rows: dict[str, list] = {k: [] for k in OBS_KEYS}
    next_rows: dict[str, list] = {k: [] for k in OBS_KEYS}
    info: dict[str, Any] = {"is_success": False, "unstable": False}
    truncated = False
    while not truncated:
        action = np.asarray(expert.act(obs), dtype=np.float32)
        if noise is not None:
            rng, std = noise
            space = env.action_space
            action = np.clip(action + rng.normal(0.0, std, action.shape), space.low, space.high).astype(np.float32)
        rows["states"].append(env.get_state())
        for k in OBS_KEYS:
            obs_rows[k].append(obs[k])
        obs, reward, _, truncated, info = env.step(action)
        for k in OBS_KEYS:
            next_rows[k].append(obs[k])
        rows["actions"].append(action)
        rows["rewards"].append(reward)
        rows["successes"].append(info["is_success"])
    n = len(rows["actions"])
    dones = np.zeros(n, dtype=np.uint8)
    dones[-1] = 1
    return Episode(
        obs={k: np.stack(v) for k, v in obs_rows.items()},
        next_obs={k: np.stack(v) for k, v in next_rows.items()},
        actions=np.stack(rows["actions"]), rewards=np.asarray(rows["rewards"]), dones=dones,
        successes=np.asarray(rows["successes"], dtype=np.uint8), states=np.stack(rows["states"]),
        success=bool(info["is_success"]), split=split, config_index=index, seed=seed,
        env_id=env.spec.id if env.spec else "", unstable=bool(info.get("unstable", False)), noisy=noise is not None,
    )


def attempt_plan(seed: int, attempt: int, taken: frozenset[int] | set[int] = frozenset(),
                 pool_size: int = SPLIT_SIZE) -> tuple[int, int]:
    """(configuration index, reset seed) of attempt number ``attempt``.

    The split's configurations are visited in an order fixed by the seed, one pass after another; an
    attempt takes the first configuration from its place in that order on that holds no demo yet
    (``taken``), so the first pass visits every configuration once and the retries after an expert's
    failures go to configurations still without a demo, never to one that has a demo already. A function of
    the seed and the file's demos: a resumed collection continues exactly where the killed one stopped."""
    order = np.random.default_rng([seed, 1]).permutation(pool_size)
    for k in range(pool_size):
        index = int(order[(attempt + k) % pool_size])
        if index not in taken:
            return index, seed * 1_000_003 + attempt
    raise UsageError(f"every one of the split's {pool_size} configurations has a demo already")


@dataclass
class CollectResult:
    path: str
    env_id: str
    kept: int
    attempts: int
    successful_attempts: int
    unstable: int
    steps: int
    wall_s: float

    @property
    def expert_success_rate(self) -> float:
        return self.successful_attempts / self.attempts if self.attempts else 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["expert_success_rate"] = self.expert_success_rate
        d["steps_per_s"] = self.steps / self.wall_s if self.wall_s else 0.0
        return d


def collect(env_name: str, episodes: int, out: str | Path, *, seed: int = 0, split: str = "train",
            keep_failed: bool = False, resume: bool = False, overwrite: bool = False,
            env_kwargs: dict[str, Any] | None = None, max_attempts: int | None = None,
            noisy_share: float | None = None, noise_std: float | None = None,
            progress: Callable[[int, int], None] | None = None) -> CollectResult:
    """Collect ``episodes`` expert demos (successful ones only unless ``keep_failed``) into ``out``.

    Attempts follow :func:`attempt_plan`; stops after ``max_attempts`` (default 3 x episodes).
    Unstable episodes (MuJoCo blow-ups) are never kept. ``progress(kept, attempts)`` is called after
    each committed attempt. A split has :data:`~pear.splits.SPLIT_SIZE` configurations and each gets at most
    one demo, so ``episodes`` is at most that: more would only repeat scenes. ``noisy_share``: the share of
    attempts (drawn from the seed, so a resumed collection draws the same) whose actions get Gaussian noise
    of std ``noise_std``, for demo sets with sub-optimal episodes (those that still succeed are kept);
    neither given is the env's standard collection (``EnvEntry.standard_noise``).
    """
    if not 1 <= episodes <= SPLIT_SIZE:
        raise UsageError(f"--episodes must be in [1, {SPLIT_SIZE}]: a split has {SPLIT_SIZE} configurations and "
                         f"each gets at most one demo (more would repeat them); got {episodes}")
    if split not in SPLITS:
        raise UsageError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise UsageError(f"--seed must be a non-negative integer, got {seed!r}")
    if max_attempts is not None and max_attempts < 1:
        raise UsageError(f"--max-attempts must be at least 1, got {max_attempts}")
    noisy_share, noise_std = pear.envs.resolve(env_name).standard_noise() if noisy_share is None and noise_std is None \
        else (noisy_share or 0.0, noise_std or 0.0)
    if not 0.0 <= noisy_share <= 1.0 or noise_std < 0.0 or (noisy_share > 0) != (noise_std > 0):
        raise UsageError(f"--noisy-share must be in [0, 1] and --noise-std > 0 with it (both or neither); "
                         f"got {noisy_share} and {noise_std}")
    entry = pear.envs.resolve(env_name)
    env_kwargs = dict(env_kwargs or {})
    pear.envs.check_options(entry.name, env_kwargs, render=False)
    out = Path(out)
    replacing = overwrite and not resume and out.is_file()
    env = pear.envs.make(entry.name, **env_kwargs)
    expert = make_expert(entry.name)
    env_args = {"env_name": entry.name, "env_id": entry.env_id, "env_kwargs": env_kwargs, "type": "pear",
                "split": split, "collect_seed": seed, "expert": type(expert).__name__}
    if noisy_share:
        env_args.update(noisy_share=noisy_share, noise_std=noise_std)
    max_attempts = max_attempts or 3 * episodes
    t0 = time.perf_counter()
    successful = unstable = steps = 0
    try:
        with DemoWriter(out, env_args, resume=resume, overwrite=overwrite) as writer:
            successful = writer.num_demos if not keep_failed else _count_successes(writer)
            taken = _configurations(writer)
            while writer.num_demos < episodes and writer.attempts < max_attempts:
                index, ep_seed = attempt_plan(seed, writer.attempts, taken)
                draw = np.random.default_rng([seed, 2, writer.attempts])  # this attempt's noise, fixed by the seed
                noise = (draw, noise_std) if noisy_share and draw.random() < noisy_share else None
                ep = rollout(env, expert, split=split, index=index, seed=ep_seed, noise=noise)
                successful += int(ep.success and not ep.unstable)
                unstable += int(ep.unstable)
                keep = not ep.unstable and (ep.success or keep_failed)
                steps += len(ep)
                writer.append(ep if keep else None)
                if keep:
                    taken.add(index)
                if progress:
                    progress(writer.num_demos, writer.attempts)
            if writer.num_demos >= episodes:
                writer.mark_complete()
            kept, attempts = writer.num_demos, writer.attempts
    except KeyboardInterrupt:
        if replacing:
            raise Interrupted(f"interrupted; {out} is as it was (the replacement was not finished)") from None
        raise Interrupted(f"interrupted; every completed episode is saved in {out} (continue with --resume)") from None
    finally:
        env.close()
    return CollectResult(str(out), entry.env_id, kept, attempts, successful, unstable, steps,
                         time.perf_counter() - t0)


def _configurations(writer: DemoWriter) -> set[int]:
    """The configuration indices that already have a demo in the file."""
    return {int(writer.data[n].attrs["config_index"]) for n in writer.data if n.startswith("demo_")
            and writer.data[n].attrs.get("committed", 0)}


def _count_successes(writer: DemoWriter) -> int:
    return sum(int(writer.data[n].attrs["success"]) for n in writer.data if n.startswith("demo_")
               and writer.data[n].attrs.get("committed", 0))
