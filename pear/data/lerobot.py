"""LeRobot v3.0 export and import with LeRobot's own writer and loader, run in LeRobot's interpreter.

LeRobot 0.5+ needs Python >= 3.12 and its own torch, so it lives in a second venv made by
``scripts/install_lerobot.sh`` (``.venv-lerobot``: lerobot[dataset] 0.6.1, h5py, and this project installed
with ``--no-deps``). :func:`export_lerobot` and :func:`import_lerobot` run in the project's interpreter: they
find LeRobot's interpreter (:func:`lerobot_python`), work out what needs the simulator (control rate, task
sentence) and run ``python -m pear.data.lerobot write|read`` there. That worker reads and writes demo files
with the project's one reader and writer (:mod:`pear.data.hdf5`) and talks to LeRobot. Nothing here
imports LeRobot or MuJoCo at module level, so the module imports in both interpreters.

One LeRobot frame per transition t of a demo:

=========================  =====================================  ======================================
feature                    from the demo file                     dtype
=========================  =====================================  ======================================
``observation.state``      ``obs/observation[t]``                 float64 (the loader gives float32)
``observation.goal``       ``obs/desired_goal[t]``                float64
``action``                 ``actions[t]``                         float32
``next.reward``            ``rewards[t]``                         float64, shape (1,)
``next.done``              ``dones[t]``                           bool, shape (1,)
``next.success``           ``successes[t]``                       bool, shape (1,)
``pear.achieved_goal``     ``obs/achieved_goal[t]``               float64 (not a policy input: no
``pear.sim_state``         ``states[t]`` (MuJoCo state)           ``observation.`` prefix)
=========================  =====================================  ======================================

Columns keep the HDF5 dtypes so that reading back is exact; LeRobot's torch loader hands float32 tensors
to policies regardless. ``meta/pear.json`` adds what frames cannot hold: ``env_args``, and per episode its
split, configuration index, seed, success and final ``next_obs`` row. fps is the environment's control
rate (1 / (MuJoCo timestep x n_substeps)); the task string is the environment's ``task`` sentence.

Outputs follow pear.outputs, on the main side: the target is refused if it exists (unless ``overwrite``) or
is the source, its lock is held while the worker runs, and the worker writes at a hidden temporary path
beside the target (with the main process's pid), which the main side renames into place once the worker
has finished (the worker opens a LeRobot dataset once with the loader before that), so an interrupted
export leaves nothing at the target (LeRobot's writer loses everything before ``finalize()``). The worker
stops when the process that started it dies; the temporary of a killed export is removed by the next one.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pear.errors import DataError, Interrupted, PearError, SystemRefused, UsageError

VENV = ".venv-lerobot"
PEAR_META = "pear.json"
#: policy-facing features, in LeRobot's column naming
FEATURES = ("observation.state", "observation.goal", "action", "next.reward", "next.done", "next.success")
Progress = Callable[[int, int], None]


# ----------------------------------------------------------------------------------- main side
def lerobot_python() -> str:
    """The interpreter that has LeRobot: ``PEAR_LEROBOT_PYTHON``, this one, or ``.venv-lerobot``."""
    chosen = os.environ.get("PEAR_LEROBOT_PYTHON")
    if chosen:
        if not Path(chosen).exists():
            raise UsageError(f"PEAR_LEROBOT_PYTHON={chosen} does not exist")
        return chosen
    if importlib.util.find_spec("lerobot") is not None:
        return sys.executable
    for root in (Path(__file__).resolve().parents[1], Path.cwd()):
        candidate = root / VENV / "bin" / "python"
        if candidate.exists():
            return str(candidate)
    raise UsageError("LeRobot is not installed: run scripts/install_lerobot.sh (a Python >= 3.12 venv with "
                     "lerobot[dataset] 0.6.1), or set PEAR_LEROBOT_PYTHON to an interpreter with lerobot and pear")


def env_facts(env_args: dict[str, Any]) -> tuple[float, str]:
    """(control rate in Hz, task sentence) of the environment a demo file was collected on."""
    import pear.envs

    name = env_args.get("env_id") or env_args.get("env_name")
    if not name:
        raise DataError("the demo file does not name its environment (env_args has no env_name)")
    env = pear.envs.make(name, **env_args.get("env_kwargs", {}))
    try:
        rate = 1.0 / env.dt
        task = env.task or f"Reach the desired goal in {pear.envs.resolve(name).env_id}."
    finally:
        env.close()
    return rate, task


def export_lerobot(src: str | os.PathLike, out: str | os.PathLike, *, repo_id: str | None = None,
                   overwrite: bool = False, progress: Progress | None = None) -> dict[str, Any]:
    """Write the committed demos of ``src`` (HDF5) as a LeRobot v3.0 dataset folder ``out``."""
    from pear.data.ids import check_dataset_id
    from pear.data.hdf5 import read_env_args, validate
    from pear.outputs import atomic_output, check_output

    src, out = Path(src), Path(out)
    report = validate(src)
    if report.errors:
        raise DataError(f"{src}: {report.errors[0]}")
    if report.info.episodes == 0:
        raise DataError(f"{src} holds no committed demos")
    check_output(out, overwrite=overwrite, inputs=[src], kind="dir")
    env_args = read_env_args(src)
    repo_id = repo_id or f"pear/{env_args.get('env_name', out.name)}"
    check_dataset_id(repo_id, "lerobot")
    python = lerobot_python()
    rate, task = env_facts(env_args)
    with atomic_output(out, overwrite=overwrite, inputs=[src], kind="dir") as tmp:
        argv = ["write", str(src.resolve()), str(tmp.resolve()), "--repo-id", repo_id, "--fps", repr(rate),
                "--task", task]
        result = _run_worker(python, argv, progress)
    return result | {"out": str(out)}


def import_lerobot(src: str | os.PathLike, out: str | os.PathLike, *, repo_id: str | None = None,
                   overwrite: bool = False, progress: Progress | None = None) -> dict[str, Any]:
    """Read a LeRobot dataset folder ``src`` with LeRobot's loader and write it as a PEAR demo file."""
    from pear.data.ids import check_dataset_id
    from pear.outputs import atomic_output, check_output

    src, out = Path(src), Path(out)
    if not (src / "meta" / "info.json").is_file():
        raise UsageError(f"{src} is not a LeRobot dataset folder (no meta/info.json)")
    check_output(out, overwrite=overwrite, inputs=[src])
    repo_id = repo_id or f"local/{src.name}"
    check_dataset_id(repo_id, "lerobot")
    python = lerobot_python()
    with atomic_output(out, overwrite=overwrite, inputs=[src]) as tmp:
        result = _run_worker(python, ["read", str(src.resolve()), str(tmp.resolve()), "--repo-id", repo_id], progress)
    return result | {"out": str(out)}


def _run_worker(python: str, argv: list[str], progress: Progress | None) -> dict[str, Any]:
    """Run the worker in LeRobot's interpreter; its stdout is JSON lines (progress, then the result)."""
    cmd = [python, "-m", "pear.data.lerobot", *argv, "--parent", str(os.getpid())]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "PYTHONNOUSERSITE": "1"}
    with tempfile.TemporaryFile() as errlog:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=errlog, stdin=subprocess.DEVNULL, env=env,
                                text=True)
        result: dict[str, Any] = {}
        try:
            for line in proc.stdout:
                msg = _parse(line)
                if "done" in msg and progress:
                    progress(msg["done"], msg["total"])
                result = msg.get("result", result)
            rc = proc.wait()
        except KeyboardInterrupt:
            proc.terminate()
            proc.wait()
            raise Interrupted("interrupted; nothing was written at the target") from None
        if rc != 0:
            errlog.seek(0)
            lines = errlog.read().decode(errors="replace").strip().splitlines()
            errors = [ln[len("error: "):] for ln in lines if ln.startswith("error: ")]
            message = errors[-1] if errors else (lines[-1] if lines else f"exit code {rc}")
            cls = {UsageError.exit_code: UsageError, DataError.exit_code: DataError,
                   SystemRefused.exit_code: SystemRefused}.get(rc, PearError)
            raise cls(f"LeRobot worker ({python}): {message}")
    return result


def _parse(line: str) -> dict[str, Any]:
    """One protocol line of the worker; anything else a library printed on stdout is ignored."""
    try:
        msg = json.loads(line)
    except json.JSONDecodeError:
        return {}
    return msg if isinstance(msg, dict) else {}


# --------------------------------------------------------------------------------- worker side
class _Orphaned(Exception):
    """The process that started the worker is gone: stop without publishing anything."""


def _emit(obj: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(obj) + "\n")
    sys.stdout.flush()


def _check_parent(parent: int) -> None:
    if parent and os.getppid() != parent:
        raise _Orphaned()


def _features(ep: Any) -> dict[str, dict[str, Any]]:
    def f(dtype: str, dim: int) -> dict[str, Any]:
        return {"dtype": dtype, "shape": (dim,), "names": None}

    return {
        "observation.state": f("float64", ep.obs["observation"].shape[1]),
        "observation.goal": f("float64", ep.obs["desired_goal"].shape[1]),
        "action": f("float32", ep.actions.shape[1]),
        "next.reward": f("float64", 1), "next.done": f("bool", 1), "next.success": f("bool", 1),
        "pear.achieved_goal": f("float64", ep.obs["achieved_goal"].shape[1]),
        "pear.sim_state": f("float64", ep.states.shape[1]),
    }


def _frames(ep: Any, task: str):
    cols = {
        "observation.state": np.asarray(ep.obs["observation"], dtype=np.float64),
        "observation.goal": np.asarray(ep.obs["desired_goal"], dtype=np.float64),
        "action": np.asarray(ep.actions, dtype=np.float32),
        "next.reward": np.asarray(ep.rewards, dtype=np.float64).reshape(-1, 1),
        "next.done": np.asarray(ep.dones, dtype=bool).reshape(-1, 1),
        "next.success": np.asarray(ep.successes, dtype=bool).reshape(-1, 1),
        "pear.achieved_goal": np.asarray(ep.obs["achieved_goal"], dtype=np.float64),
        "pear.sim_state": np.asarray(ep.states, dtype=np.float64),
    }
    for t in range(len(ep)):
        frame = {k: v[t] for k, v in cols.items()}
        frame["task"] = task
        yield frame


def _write(src: Path, out: Path, repo_id: str, fps: float, task: str, parent: int) -> dict:
    """Build the LeRobot dataset at ``out``, a temporary path the calling process chose and renames into
    place (it holds the target's lock)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from pear.data.hdf5 import OBS_KEYS, iter_demos, read_env_args, validate

    report = validate(src)
    if report.errors:
        raise DataError(f"{src}: {report.errors[0]}")
    total = report.info.episodes
    if total == 0:
        raise DataError(f"{src} holds no committed demos")
    if out.exists():
        raise UsageError(f"{out} exists (the worker writes a new temporary folder)")
    ds = None
    try:
        fps_value: float | int = int(round(fps)) if abs(fps - round(fps)) < 1e-9 else fps
        episodes_meta = []
        for i, ep in enumerate(iter_demos(src)):
            _check_parent(parent)
            if ds is None:
                ds = LeRobotDataset.create(repo_id=repo_id, fps=fps_value, features=_features(ep), root=out,
                                           use_videos=False)
            for frame in _frames(ep, task):
                ds.add_frame(frame)
            ds.save_episode()
            episodes_meta.append({"split": ep.split, "config_index": ep.config_index, "seed": ep.seed,
                                  "success": ep.success, "unstable": ep.unstable, "noisy": ep.noisy, "length": len(ep),
                                  "final_next_obs": {k: ep.next_obs[k][-1].tolist() for k in OBS_KEYS}})
            _emit({"done": i + 1, "total": total})
        ds.finalize()
        meta = {"pear_lerobot_version": 1, "source": src.name, "env_args": read_env_args(src), "task": task,
                "control_rate_hz": fps, "episodes": episodes_meta}
        (out / "meta" / PEAR_META).write_text(json.dumps(meta))
        check = LeRobotDataset(repo_id, root=out, video_backend="pyav")  # the loader must accept it
        if check.num_episodes != total or check.num_frames != report.info.steps:
            raise DataError(f"LeRobot reads back {check.num_episodes} episodes / {check.num_frames} frames, "
                            f"expected {total} / {report.info.steps}")
        _check_parent(parent)
    finally:
        if ds is not None:  # else LeRobot's writer finalizes itself at exit, into the deleted folder
            with contextlib.suppress(Exception):
                ds.finalize()
    return {"out": str(out), "repo_id": repo_id, "episodes": total, "frames": report.info.steps, "fps": fps_value,
            "task": task}


def _columns(ds: Any) -> dict[str, np.ndarray]:
    """Every column of the loaded dataset as a numpy array in its stored dtype (the torch view is float32)."""
    table = ds.hf_dataset.with_format("arrow")[:]
    cols: dict[str, np.ndarray] = {}
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        if hasattr(col, "flatten") and hasattr(col.type, "list_size"):
            cols[name] = col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), col.type.list_size)
        else:
            cols[name] = col.to_numpy(zero_copy_only=False)
    return cols


def _read(src: Path, out: Path, repo_id: str, parent: int) -> dict:
    """Write the LeRobot dataset ``src`` as a demo file at ``out``, a temporary path the calling process
    chose and renames into place (it holds the target's lock)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from pear.data.hdf5 import DemoWriter, Episode

    ds = LeRobotDataset(repo_id, root=src, video_backend="pyav")
    missing = [k for k in ("observation.state", "action") if k not in ds.features]
    if missing:
        raise DataError(f"{src}: LeRobot dataset has no {', '.join(missing)} feature")
    cols = _columns(ds)
    n_frames = len(cols["action"])
    meta_path = src / "meta" / PEAR_META
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    ep_meta = meta.get("episodes", [])
    env_args = meta.get("env_args") or {"env_id": "", "type": "lerobot", "repo_id": repo_id, "fps": ds.fps}
    order = np.argsort(cols["index"], kind="stable")
    cols = {k: v[order] for k, v in cols.items()}
    ep_index = cols["episode_index"].astype(np.int64)
    starts = np.flatnonzero(np.r_[True, ep_index[1:] != ep_index[:-1]])
    ends = np.r_[starts[1:], n_frames]

    def col(name: str, dtype: Any, dim_default: int = 0) -> np.ndarray:
        if name in cols:
            return cols[name].astype(dtype).reshape(n_frames, -1)
        return np.zeros((n_frames, dim_default), dtype=dtype)

    state, goal, achieved = (col("observation.state", np.float64), col("observation.goal", np.float64),
                             col("pear.achieved_goal", np.float64))
    actions, sim = col("action", np.float32), col("pear.sim_state", np.float64)
    rewards = col("next.reward", np.float64, 1)[:, 0]
    successes = col("next.success", np.uint8, 1)[:, 0]
    dones = col("next.done", np.uint8, 1)[:, 0]
    with DemoWriter(out, env_args, lock=False) as writer:
        for i, (a, b) in enumerate(zip(starts, ends)):
            _check_parent(parent)
            m = ep_meta[i] if i < len(ep_meta) else {}
            obs = {"observation": state[a:b], "achieved_goal": achieved[a:b], "desired_goal": goal[a:b]}
            final = m.get("final_next_obs") or {k: v[-1] for k, v in obs.items()}
            nxt = {k: np.concatenate([v[1:], np.asarray(final[k], dtype=np.float64).reshape(1, -1)])
                   for k, v in obs.items()}
            ep_dones = dones[a:b].copy()
            ep_dones[-1] = 1
            writer.append(Episode(
                obs=obs, next_obs=nxt, actions=actions[a:b], rewards=rewards[a:b], dones=ep_dones,
                successes=successes[a:b], states=sim[a:b], success=bool(m.get("success", successes[b - 1])),
                split=m.get("split", "train"), config_index=int(m.get("config_index", i)),
                seed=int(m.get("seed", 0)), unstable=bool(m.get("unstable", False)),
                noisy=bool(m.get("noisy", False))))
            _emit({"done": i + 1, "total": len(starts)})
        writer.mark_complete()
    _check_parent(parent)
    return {"out": str(out), "episodes": int(len(starts)), "frames": int(n_frames), "fps": ds.fps}


def main(argv: list[str] | None = None) -> int:
    """Worker entry point (``python -m pear.data.lerobot``), run inside LeRobot's interpreter."""
    p = argparse.ArgumentParser(prog="python -m pear.data.lerobot", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="HDF5 demo file -> LeRobot dataset folder")
    w.add_argument("src", type=Path)
    w.add_argument("out", type=Path)
    w.add_argument("--fps", type=float, required=True)
    w.add_argument("--task", required=True)
    r = sub.add_parser("read", help="LeRobot dataset folder -> HDF5 demo file")
    r.add_argument("src", type=Path)
    r.add_argument("out", type=Path)
    for q in (w, r):
        q.add_argument("--repo-id", required=True)
        q.add_argument("--parent", type=int, default=0, help="stop if this process (the caller) dies")
    a = p.parse_args(argv)
    from pear.outputs import remove

    try:
        return _main(a)
    finally:  # a worker that did not finish leaves nothing: nobody will rename its temporary into place
        if not getattr(a, "finished", False):
            remove(a.out)


def _main(a: argparse.Namespace) -> int:
    try:
        if a.cmd == "write":
            result = _write(a.src, a.out, a.repo_id, a.fps, a.task, a.parent)
        else:
            result = _read(a.src, a.out, a.repo_id, a.parent)
    except _Orphaned:
        sys.stderr.write("error: the calling process exited; nothing was written\n")
        return Interrupted.exit_code
    except PearError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return exc.exit_code
    except OSError as exc:  # the file system refused (read-only, full ...)
        from pear.errors import os_error
        err = os_error(exc)
        sys.stderr.write(f"error: {err}\n")
        return err.exit_code
    except (ValueError, KeyError) as exc:  # LeRobot and pyarrow report bad datasets this way
        sys.stderr.write(f"error: {type(exc).__name__}: {' '.join(str(exc).split())}\n")
        return DataError.exit_code
    a.finished = True
    _emit({"result": result})
    return 0


if __name__ == "__main__":
    sys.exit(main())
