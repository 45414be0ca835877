"""`pear render` produces a real picture (skipped, with the reason, where no OpenGL backend exists)."""

import ctypes.util
import os
import subprocess
import sys

import numpy as np
import pytest

import pear.envs

HAVE_OSMESA = ctypes.util.find_library("OSMesa") is not None
pytestmark = pytest.mark.skipif(not HAVE_OSMESA and "DISPLAY" not in os.environ,
                                reason="no OpenGL backend: install libosmesa6 (MUJOCO_GL=osmesa) to render on CPU")


@pytest.mark.parametrize("name", sorted(pear.envs.REGISTRY))
def test_render_writes_a_nonblank_png(name, tmp_path):
    import matplotlib.image

    out = tmp_path / f"{name}.png"
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    subprocess.run([sys.executable, "-m", "pear_cli", "render", "--env", name, "--out", str(out),
                    "--width", "160", "--height", "120"], check=True, env=env, capture_output=True)
    img = matplotlib.image.imread(out)
    assert img.shape[:2] == (120, 160)
    assert np.std(img[..., :3]) > 0.02  # not a blank frame


@pytest.mark.parametrize("name", ["pick", "maze"])
def test_project_finds_a_drawn_marker_in_the_image(name):
    """env.project() lands on the pixels a marker changed (a picture numbers its subgoals there)."""
    code = f"""
import numpy as np, pear.envs
env = pear.envs.make({name!r}, render_mode="rgb_array", width=320, height=240)
obs, _ = env.reset(options={{"split": "test", "index": 0}})
for off in ([0.05, 0.03, 0.02], [0.0, -0.1, 0.05]):
    p = obs["achieved_goal"] + np.array(off)
    env.render_markers = []
    a = env.render().astype(int)
    env.render_markers = [(p, (0.0, 1.0, 0.0, 1.0), 0.01)]
    b = env.render().astype(int)
    ys, xs = np.nonzero((np.abs(a - b).sum(-1) > 30) & (b[..., 1] > b[..., 0] + 60) & (b[..., 1] > b[..., 2] + 60))
    u, v = env.project(p)[0]
    assert len(xs) and abs(xs.mean() - u) < 4 and abs(ys.mean() - v) < 4, (xs.mean(), ys.mean(), u, v)
env.close()
"""
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
