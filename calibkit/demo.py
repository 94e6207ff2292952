"""Stages of ``calibkit demo``: each runs on synthetic data and returns a summary line."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def stage_camera(*, out_dir: Path, seed: int) -> str:
    """Project random points through a distorted camera, lift them back with their
    depth, and report the worst 3D error; writes the camera to ``camera.yaml``."""
    from calibkit.camera import CameraModel, save_camera

    rng = np.random.default_rng(seed)
    cam = CameraModel(
        K=np.array([[615.0, 0.0, 320.5], [0.0, 615.0, 240.5], [0.0, 0.0, 1.0]]),
        dist=np.array([-0.12, 0.05, 4e-4, -3e-4, -0.01]),
        model="plumb_bob",
        width=640,
        height=480,
        name="demo_rgbd",
    )
    n = 10_000
    z = rng.uniform(0.3, 2.0, n)
    uv_true = np.column_stack([rng.uniform(0, 639, n), rng.uniform(0, 479, n)])
    p = cam.unproject(uv_true, z)
    uv = cam.project(p)
    p_back = cam.unproject(uv, p[:, 2])
    err = float(np.nanmax(np.linalg.norm(p_back - p, axis=1)))
    save_camera(out_dir / "camera.yaml", cam)
    return f"{n} points, worst round-trip error {err * 1e3:.2e} mm (camera.yaml written)"
