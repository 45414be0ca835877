"""Minari export (`pear dataset convert FILE.h5 --to minari`) through Minari's own `create_dataset_from_buffers`.

Each committed demo becomes one episode: N+1 Dict observations (the obs rows plus the final next_obs row),
N actions and rewards, ``terminations`` all False (reaching a goal does not end a PEAR episode) and
``truncations`` True at the last step, and ``infos["is_success"]`` for all N+1 states. The environment's
spec (id and kwargs) is recorded, so ``dataset.recover_environment()`` rebuilds it where pear is installed.

``out`` is a Minari datasets root (what ``MINARI_DATASETS_PATH`` points at); the dataset lands in
``out/<dataset_id>``, built under a temporary root beside ``out`` (hidden, with the writer's pid) and renamed
into place when complete, under the lock of ``out/<dataset_id>`` (pear.outputs). Load it with
``MINARI_DATASETS_PATH=out`` and ``minari.load_dataset(dataset_id)``. Needs ``pear-hrl[minari]``.
"""

from __future__ import annotations

import contextlib
import gc
import io
import os
import shutil
import sys
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pear.errors import DataError, UsageError, os_errno, os_error
from pear.outputs import OutputLock, check_output, publish, remove, remove_stale, temp_path

NAMESPACE_METADATA = "namespace_metadata.json"


def default_dataset_id(env_name: str) -> str:
    return f"pear/{env_name}/expert-v0"


def export_minari(src: str | os.PathLike, out: str | os.PathLike, *, dataset_id: str | None = None,
                  overwrite: bool = False, progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Write the committed demos of ``src`` as Minari dataset ``dataset_id`` under the datasets root ``out``."""
    try:
        import minari
        from minari.data_collector import EpisodeBuffer
    except ImportError:
        raise UsageError("Minari export needs Minari: pip install 'pear-hrl[minari]'") from None
    import pear.envs
    from pear.data.hdf5 import OBS_KEYS, read_demos, read_env_args

    from pear.data.ids import check_dataset_id

    src, out = Path(src), Path(out).resolve()  # Minari mishandles relative roots
    demos = read_demos(src)
    if not demos:
        raise DataError(f"{src} holds no committed demos")
    env_args = read_env_args(src)
    entry = pear.envs.resolve(env_args.get("env_id") or env_args.get("env_name", ""))
    dataset_id = dataset_id or default_dataset_id(entry.name)
    check_dataset_id(dataset_id, "minari")
    target = out / dataset_id
    check_output(out, overwrite=True, inputs=[src], kind="dir")
    check_output(target, overwrite=overwrite, inputs=[src], kind="dir")
    with OutputLock(target):
        check_output(target, overwrite=overwrite, inputs=[src], kind="dir")
        remove_stale(out)
        env = pear.envs.make(entry.name, **env_args.get("env_kwargs", {}))
        tmp_root = temp_path(out)
        previous = os.environ.get("MINARI_DATASETS_PATH")
        try:
            buffers = []
            for i, ep in enumerate(demos):
                seq = {k: ep.state_sequence(k) for k in OBS_KEYS}
                buffers.append(EpisodeBuffer(
                    id=i, seed=ep.seed, options={"split": ep.split, "index": ep.config_index},
                    observations=seq, actions=np.asarray(ep.actions, dtype=np.float32),
                    rewards=np.asarray(ep.rewards, dtype=np.float64), terminations=np.zeros(len(ep), dtype=bool),
                    truncations=np.asarray(ep.dones, dtype=bool),
                    infos={"is_success": np.asarray(env.success(seq["achieved_goal"], seq["desired_goal"]),
                                                    dtype=bool)}))
                if progress:
                    progress(i + 1, len(demos))
            tmp_root.mkdir(parents=True)
            os.environ["MINARI_DATASETS_PATH"] = str(tmp_root)
            chatter = io.StringIO()
            try:
                # advisory notes (no code_permalink, author_email, eval_env) are dropped; after a failed write
                # h5py's destructors print each repeated failure as a traceback, dropped too (one line says it)
                with warnings.catch_warnings(), contextlib.redirect_stderr(chatter):
                    warnings.simplefilter("ignore", UserWarning)
                    minari.create_dataset_from_buffers(
                        dataset_id, buffers, env=env, algorithm_name=env_args.get("expert", "scripted expert"),
                        author="pear", description=f"{len(demos)} scripted-expert demos of {entry.env_id} from "
                        f"{src.name}", data_format="hdf5")
            except (OSError, RuntimeError) as exc:  # a full disk, a read-only root (h5py: either, with an errno)
                if isinstance(exc, RuntimeError) and not os_errno(exc):
                    raise
                failure = os_error(exc, target)
                del exc
                with contextlib.redirect_stderr(chatter):
                    gc.collect()  # the failed file's h5py objects go now, while their echoes are dropped
                raise failure from None
            sys.stderr.write(chatter.getvalue())
            _publish(tmp_root, out, dataset_id)
        finally:
            env.close()
            if previous is None:
                os.environ.pop("MINARI_DATASETS_PATH", None)
            else:
                os.environ["MINARI_DATASETS_PATH"] = previous
            remove(tmp_root)
    return {"out": str(target), "dataset_id": dataset_id, "episodes": len(demos),
            "steps": int(sum(len(ep) for ep in demos)), "load": f"MINARI_DATASETS_PATH={out} "
            f"python -c \"import minari; minari.load_dataset('{dataset_id}')\""}


def _publish(tmp_root: Path, out: Path, dataset_id: str) -> None:
    """Move the finished dataset (and any namespace metadata ``out`` lacks) from the temporary root."""
    parts = Path(dataset_id).parts
    for depth in range(1, len(parts)):
        ns = Path(*parts[:depth])
        meta = tmp_root / ns / NAMESPACE_METADATA
        if meta.exists() and not (out / ns / NAMESPACE_METADATA).exists():
            (out / ns).mkdir(parents=True, exist_ok=True)
            shutil.copy2(meta, out / ns / NAMESPACE_METADATA)
    target = out / dataset_id
    target.parent.mkdir(parents=True, exist_ok=True)
    publish(tmp_root / dataset_id, target)  # --overwrite: the old one moves aside first, is deleted last
