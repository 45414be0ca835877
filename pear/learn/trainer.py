"""The one environment loop shared by every algorithm: collect an episode, update, re-populate, evaluate.

A run folder holds ``config.json`` (the resolved :class:`~pear.learn.presets.TrainConfig`), ``metrics.jsonl``
(one row per point of the evaluation grid) and ``checkpoint.pt`` (agent, buffers, RNG states, counters),
written atomically at every evaluation, and (``snapshots``) ``snapshots/step_<env_steps>.pt``, the
weights-only policy of every evaluation, so pictures can show how the policy changed over training.
Episodes start on explicitly chosen train configurations and evaluation uses the deterministic actor on
fixed configurations, so on CPU a run is a function of its config: the same seed gives the same metrics,
and ``resume`` after a kill gives the uninterrupted run's. Evaluation has no side effects on training, so
(``eval_async``) a grid point's evaluation runs in a forked copy of the process while training goes on.
"""

from __future__ import annotations

import json
import os
import resource
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch

import pear.envs
from pear.errors import DataError, SystemRefused, UsageError
from pear.learn import provenance
from pear.learn.agents import EnvSpec, demo_arrays, make_agent
from pear.learn.evaluation import evaluate, rollout
from pear.learn.forked import ForkedCall
from pear.learn.config import TrainConfig
from pear.learn.demo_files import demo_env_kwargs, needs_demos  # noqa: F401 (demo_env_kwargs: part of this API)
from pear.learn.relabel import DemoArrays
from pear.learn.run_folder import (CHECKPOINT, CONFIG, DEMO0_FILE, DEMOS_FILE, ENV_FILE, METRICS, SNAPSHOTS, add_provenance,
                                   atomic_save, atomic_write_text, read_config, snapshot_path, write_metrics)
from pear.outputs import OutputLock, remove_stale_in
from pear.splits import SPLIT_SIZE

#: the fields of a metrics row that its evaluation fills in
EVAL_KEYS = ("test_success", "test_episodes", "train_success", "train_episodes", "nonstationarity")


def load_demos(cfg: TrainConfig) -> list[DemoArrays]:
    """Successful train-split demos of ``cfg.demos`` (none for algorithms without imitation)."""
    if not cfg.demos:
        if needs_demos(cfg):
            raise UsageError(f"algo {cfg.algo} needs demonstrations: pass --demos FILE.h5")
        return []
    from pear.data.hdf5 import read_demos
    if Path(cfg.demos).is_dir():
        raise SystemRefused(f"{cfg.demos} is a folder, not a demo file")
    if not Path(cfg.demos).is_file():
        raise UsageError(f"demo file not found: {cfg.demos}")
    demos = demo_arrays(read_demos(cfg.demos, split="train"), cfg.n_demos, cfg.demo_tail)
    if not demos and needs_demos(cfg):
        raise DataError(f"{cfg.demos} holds no successful train-split demos")
    return demos


def check_demo_shapes(env: Any, demos: Sequence[DemoArrays], cfg: TrainConfig) -> None:
    """DataError unless every demo has the env's observation, goal and (env-step agents) action sizes."""
    space = env.observation_space
    want = {"observation": space["observation"].shape, "achieved goal": space["achieved_goal"].shape,
            "desired goal": space["desired_goal"].shape}
    if not cfg.structure.primitives:  # a primitive agent acts in primitives, never with the demos' actions
        want["action"] = env.action_space.shape
    for d in demos:
        got = {"observation": d.obs.shape[1:], "achieved goal": d.ag.shape[1:], "desired goal": d.goal.shape[1:],
               "action": d.actions.shape[1:]}
        for what, shape in want.items():
            if got[what] != tuple(shape):
                raise DataError(f"{cfg.demos}: the demos' {what} has size {got[what]}, env {cfg.env} has "
                                f"{tuple(shape)} (demos of another env or env option?)")


def _no_nan(row: dict[str, Any]) -> dict[str, Any]:
    return {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in row.items()}


class Trainer:
    """Owns the env, the agent and the run folder; :meth:`run` trains to ``cfg.steps``."""

    def __init__(self, cfg: TrainConfig, out: str | os.PathLike, *, demos: Sequence[DemoArrays] | None = None,
                 env_factory: Callable[[], Any] | None = None, device: torch.device | str = "cpu",
                 tensorboard: str | os.PathLike | None = None) -> None:
        """``device``: where the networks, optimisers and batches live (the envs step on the CPU); not part
        of the config: a run continues on another device with the same numbers up to rounding.
        ``tensorboard``: a folder for TensorBoard event files with every metrics row's numbers as scalars
        at its env steps (needs the ``tensorboard`` package)."""
        self.cfg, self.out, self.device = cfg, Path(out), torch.device(device)
        self._board = _board(tensorboard) if tensorboard is not None else None
        torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.env_kwargs = env_kwargs = demo_env_kwargs(cfg) if env_factory is None else {}
        factory = env_factory or (lambda: pear.envs.make(cfg.env, **env_kwargs))
        if cfg.structure.primitives:  # raps: one agent step is one primitive, in training and evaluation
            if cfg.imitation.term != "none":
                raise UsageError("primitives: demo actions are env actions, not primitives; use il=none")
            from pear.envs.primitives import PrimitiveEnv
            make_base = factory
            factory = lambda: PrimitiveEnv(make_base(), max_steps=cfg.structure.c or None)
        self.env, self.eval_env = factory(), factory()
        if cfg.train_configs == "fresh" and not hasattr(self.env.unwrapped, "sample_training_config"):
            raise UsageError(f"train_configs=fresh needs an env that draws fresh configurations; {cfg.env} does not")
        self.demos = list(demos) if demos is not None else load_demos(cfg)
        check_demo_shapes(self.env, self.demos, cfg)
        self.spec = EnvSpec.from_env(self.env, self.demos, cfg.structure.c, cfg.structure.subgoal_space)
        if cfg.replay.buffer_size < self.spec.horizon + 1:
            raise UsageError(f"buffer_size {cfg.replay.buffer_size} cannot hold one episode of {cfg.env}: it must "
                             f"be at least {self.spec.horizon + 1}")
        self.agent = make_agent(cfg, self.spec, self.demos, self.rng, self.device)
        self.env_steps = self.episodes = 0
        self.next_eval = 0
        self.next_repop = 0
        self.wall = 0.0
        self.metrics: list[dict[str, Any]] = []
        self.pending_eval = False  # the last metrics row still awaits its evaluation
        self._eval_job: ForkedCall | None = None
        self._losses: dict[str, list[float]] = {}
        self._train_success: list[float] = []
        self._relabel_log: list[dict[str, Any]] = []  # re-populations since the last metrics row

    # ------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict[str, Any]:
        return {"config": json.loads(self.cfg.to_json()), "agent": self.agent.state_dict(),
                "counters": {"env_steps": self.env_steps, "episodes": self.episodes, "next_eval": self.next_eval,
                             "next_repop": self.next_repop, "wall": self.wall, "pending_eval": self.pending_eval,
                             "relabel_log": self._relabel_log},
                "metrics": self.metrics, "rng": self.rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
                "relabel_seconds": getattr(self.agent, "relabel_seconds", 0.0)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.agent.load_state_dict(state["agent"])
        c = state["counters"]
        self.env_steps, self.episodes = c["env_steps"], c["episodes"]
        self.next_eval, self.next_repop, self.wall = c["next_eval"], c["next_repop"], c["wall"]
        self.pending_eval = bool(c.get("pending_eval", False))  # the agent is as it was at that row's grid point
        self._relabel_log = list(c.get("relabel_log", []))
        self.metrics = list(state["metrics"])
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        self.agent.relabel_seconds = state["relabel_seconds"]

    def save(self) -> None:
        """After an evaluation: its policy snapshot first (so no checkpoint lacks its snapshots; a run cut
        in between rewrites the same file on resume), then checkpoint and metrics."""
        if self.cfg.eval.snapshots:
            path = snapshot_path(self.out, self.env_steps)
            path.parent.mkdir(exist_ok=True)
            snap = {"env_steps": self.env_steps, "step": self.metrics[-1]["step"], "policy": self.agent.policy_state()}
            atomic_save(snap, path)
        atomic_save(self.state_dict(), self.out / CHECKPOINT)
        self._write_metrics()

    def _write_metrics(self) -> None:
        """The finished rows only: a row awaiting its evaluation is in the checkpoint, not in the file."""
        write_metrics(self.out / METRICS, self.metrics[:-1] if self.pending_eval else self.metrics)

    def resume(self) -> bool:
        """Load the run folder's checkpoint if there is one (config must match, but for ``threads``: like
        the device, the thread count moves rounding only, and provenance records each start's); False
        otherwise."""
        path = self.out / CHECKPOINT
        if not path.exists():
            return False
        state = read_checkpoint(path, self.device)
        # fields added since the run started take their defaults
        try:
            started = TrainConfig.from_dict(state["config"])
        except (KeyError, TypeError, UsageError) as exc:
            raise DataError(f"{path}: no readable config in the checkpoint ({exc})") from None
        started.threads = self.cfg.threads
        if json.loads(started.to_json()) != json.loads(self.cfg.to_json()):
            raise UsageError(f"{self.out} was started with another config; use a new --out or the same options")
        self.load_checkpoint(state, path)
        return True

    def load_checkpoint(self, state: Any, path: Path) -> None:
        """:meth:`load_state_dict`, with a checkpoint that does not fit this agent as bad data."""
        try:
            self.load_state_dict(state)
        except (KeyError, IndexError, TypeError, ValueError, RuntimeError, AttributeError) as exc:
            raise DataError(f"{path} does not fit the run's config ({type(exc).__name__}: "
                            f"{' '.join(str(exc).split())[:300]})") from None

    # ------------------------------------------------------------ loop
    def _eval_fields(self, final: bool) -> dict[str, Any]:
        """The evaluation of a metrics row (:data:`EVAL_KEYS`): the agent as it is now, on fixed configurations."""
        cfg = self.cfg
        test = evaluate(self.eval_env, self.agent, "test", cfg.eval.final_episodes if final else cfg.eval.episodes)
        # the final row holds both protocols: held-out test configurations and, as the authors' code measured
        # success, the train configurations
        train = evaluate(self.eval_env, self.agent, "train",
                         (cfg.eval.final_train_episodes or cfg.eval.train_episodes) if final else cfg.eval.train_episodes)
        return {"test_success": test["success"], "test_episodes": test["episodes"],
                "train_success": train["success"], "train_episodes": train["episodes"],
                "nonstationarity": test["nonstationarity"]}

    def _grid_row(self, final: bool) -> dict[str, Any]:
        """A metrics row's training side (counters, mean losses since the last row, timing); its
        :data:`EVAL_KEYS` stay None until :meth:`_eval_fields` fills them."""
        row: dict[str, Any] = {
            "step": self.next_eval if not final else self.env_steps, "env_steps": self.env_steps,
            "episodes": self.episodes, **dict.fromkeys(EVAL_KEYS),
            "rollout_success": float(np.mean(self._train_success)) if self._train_success else float("nan"),
        }
        row.update({k: float(np.mean(v)) for k, v in sorted(self._losses.items())})
        if self._relabel_log:
            row["relabel"] = self._relabel_log
        row.update(wall_time=round(self.wall, 2), relabel_time=round(getattr(self.agent, "relabel_seconds", 0.0), 3))
        self._losses, self._train_success, self._relabel_log = {}, [], []
        return _no_nan(row)

    def _start_eval(self) -> None:
        """Evaluate the last row's grid point: in a forked child (``eval_async``) or here and now."""
        self.pending_eval = True
        # a CUDA context does not survive fork: on a GPU the trainer evaluates in-process
        if self.cfg.eval.fork and ForkedCall.available and self.device.type == "cpu":
            self._eval_job = ForkedCall(lambda: self._eval_fields(final=False))
        else:
            self._finish_eval(self._eval_fields(final=False))

    def _finish_eval(self, fields: dict[str, Any]) -> None:
        self.metrics[-1].update(_no_nan(fields))
        self.pending_eval, self._eval_job = False, None
        self._publish(self.metrics[-1])

    def _publish(self, row: dict[str, Any]) -> None:
        """A completed metrics row's numbers to TensorBoard (when asked for), at the row's env steps; each
        re-population's statistics as ``relabel/<name>`` at its own env steps."""
        if self._board is None:
            return
        for key, value in row.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and key not in ("step", "env_steps"):
                self._board.add_scalar(key, value, global_step=row["env_steps"])
        for entry in row.get("relabel", []):
            for key, value in entry.items():
                if isinstance(value, (int, float)) and key != "env_steps":
                    self._board.add_scalar(f"relabel/{key}", value, global_step=entry["env_steps"])
        self._board.flush()

    def _collect_eval(self, block: bool, progress: Callable[[int, dict | None], None] | None) -> None:
        """Fill the pending row from its child once it has finished (``block``: wait for it), and report it."""
        job = self._eval_job
        if job is None or not (block or job.done()):
            return
        self._finish_eval(job.result())
        self._write_metrics()
        if progress:
            progress(self.env_steps, self.metrics[-1])

    def run(self, progress: Callable[[int, dict | None], None] | None = None) -> list[dict[str, Any]]:
        """Train until ``cfg.steps`` env steps, then a final evaluation with ``final_eval_episodes``.
        ``progress(env_steps, row)`` comes after every episode (row None) and when a metrics row is
        complete: at once when evaluating in-process, when the child reports with ``eval_async``."""
        with self.lock():
            return self._run(progress)

    def lock(self) -> OutputLock:
        """The run folder's lock, held while training writes it: a second trainer of the same folder (a
        second `pear train`, the orphan of a killed sweep) gets one line instead of writing over it."""
        if self.out.exists() and not self.out.is_dir():
            raise SystemRefused(f"{self.out} is a file; a run folder is meant")
        return OutputLock(self.out)

    def _run(self, progress: Callable[[int, dict | None], None] | None) -> list[dict[str, Any]]:
        cfg = self.cfg
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise SystemRefused(f"{self.out} is a file; a run folder is meant") from None
        remove_stale_in(self.out)
        remove_stale_in(self.out / SNAPSHOTS)
        atomic_write_text(self.out / CONFIG, cfg.to_json())
        env_file = {"env": cfg.env, "env_kwargs": self.env_kwargs}
        if ":" not in cfg.env:  # the version: a later short name may mean another (run_folder.recorded_env)
            env_file["env_id"] = pear.envs.resolve(cfg.env).env_id
        atomic_write_text(self.out / ENV_FILE, json.dumps(env_file, sort_keys=True))
        if cfg.demos and Path(cfg.demos).is_file():
            from pear.data.hdf5 import describe
            atomic_write_text(self.out / DEMOS_FILE, json.dumps(describe(cfg.demos), sort_keys=True))
        if cfg.structure.levels == 2 and cfg.relabel.mode != "none" and self.demos:
            # the demo whose cuts every metrics row's relabel entries list (demo0_subgoals), for pictures
            d = self.demos[0]
            atomic_write_text(self.out / DEMO0_FILE, json.dumps({"achieved_goal": np.round(d.ag, 5).tolist(),
                                                                 "desired_goal": np.round(d.goal[0], 5).tolist()}))
        add_provenance(self.out, provenance.record(cfg.threads, self.device))
        t0 = time.perf_counter() - self.wall
        if self.pending_eval:  # resumed from a checkpoint written while its row's evaluation ran
            self._start_eval()
        try:
            self._loop(t0, progress)
        finally:
            if self._eval_job is not None:
                self._eval_job.cancel()
                self._eval_job = None
            if self._board is not None:
                self._board.close()
        return self.metrics

    def _loop(self, t0: float, progress: Callable[[int, dict | None], None] | None) -> None:
        cfg = self.cfg
        p = cfg.relabel.repopulate_every
        while True:
            if self.env_steps >= self.next_repop and (self.next_repop == 0 or p > 0):
                stats = self.agent.repopulate()
                if stats is not None:
                    self._relabel_log.append({"env_steps": self.env_steps, **stats})
                self.next_repop = self.env_steps + p if p > 0 else float("inf")
            if self.env_steps >= self.next_eval and self.env_steps < cfg.steps:
                self._collect_eval(True, progress)
                self.wall = time.perf_counter() - t0
                self.metrics.append(self._grid_row(final=False))
                self._start_eval()
                self.next_eval += cfg.eval.every
                self.wall = time.perf_counter() - t0
                self.save()
                if progress and not self.pending_eval:
                    progress(self.env_steps, self.metrics[-1])
            if self.env_steps >= cfg.steps:
                break
            if cfg.train_configs == "fresh":
                index, config = -1, self.env.unwrapped.sample_training_config(self.rng)
            else:
                index, config = self.rng.integers(SPLIT_SIZE), None
            success, ns, steps = rollout(self.env, self.agent, "train", index, deterministic=False, learn=True,
                                         config=config)
            self.env_steps += steps
            self.episodes += 1
            self._train_success.append(float(success))
            for k, v in self.agent.update(cfg.replay.updates_per_episode).items():
                self._losses.setdefault(k, []).append(v)
            self._collect_eval(False, progress)
            if progress:
                progress(self.env_steps, None)
        self._collect_eval(True, progress)
        if not self.metrics or self.metrics[-1].get("final") is not True:
            self.wall = time.perf_counter() - t0
            row = self._grid_row(final=True)
            row.update(_no_nan(self._eval_fields(final=True)))
            row["final"] = True
            self.metrics.append(row)
            self._publish(row)
            self.wall = time.perf_counter() - t0
            self.save()
            usage = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
            add_provenance(self.out, {"finished": provenance.now(), "wall_time": round(self.wall, 2),
                                      "cpu_seconds": round(sum(u.ru_utime + u.ru_stime for u in usage), 1)},
                           update=True)
            if progress:
                progress(self.env_steps, row)


def _board(folder: str | os.PathLike):
    """A TensorBoard writer into ``folder``; a one-line usage error where TensorBoard is not installed."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise UsageError("--tensorboard needs TensorBoard: pip install 'pear-hrl[tensorboard]'") from None
    return SummaryWriter(log_dir=str(folder))


def load_run(run: str | os.PathLike, *, demos_path: str | None = None, device: torch.device | str = "cpu"):
    """(trainer, config) of a run folder with its checkpoint loaded onto ``device`` (whichever device it was
    saved from), for eval and relabel."""
    run = Path(run)
    if not (run / CONFIG).is_file() or not (run / CHECKPOINT).is_file():
        raise UsageError(f"{run} is not a run folder (needs {CONFIG} and {CHECKPOINT})")
    cfg = read_config(run)
    if demos_path:
        cfg.demos = demos_path
    demos = load_demos(cfg) if cfg.demos and Path(cfg.demos).exists() else []
    trainer = Trainer(cfg, run, demos=demos, device=device)
    trainer.load_checkpoint(read_checkpoint(run / CHECKPOINT, trainer.device), run / CHECKPOINT)
    return trainer, cfg


def read_checkpoint(path: Path, device: torch.device) -> dict[str, Any]:
    """A checkpoint onto ``device``; DataError for a torn, foreign or damaged file."""
    try:
        state = torch.load(path, weights_only=False, map_location=device)
    except Exception as exc:  # a torn or foreign file: the atomic writer never leaves one
        raise DataError(f"cannot read checkpoint {path}: {' '.join(str(exc).split())[:300]}") from None
    if not isinstance(state, dict):
        raise DataError(f"cannot read checkpoint {path}: not a checkpoint of this project")
    return state
