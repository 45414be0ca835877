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
