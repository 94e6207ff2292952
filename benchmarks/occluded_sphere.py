"""Occluded fruit (issue 18 B): the `sphere` estimator against `weighted_centroid` on
scenes with tilted planar leaves (`synth scene --leaves tilted`: one or two leaves of
1.0–1.4× the fruit, tilted 0.1–0.3 rad, 2–6 cm in front, sometimes one behind, plus the
neighbours' leaves), fruit of 70 mm at 0.3–0.7 m, light depth holes, boxes of the visible
part. Per occlusion level and seed: 3D RMSE and median error to the true centre of both
estimators and their ratio (target: sphere RMSE <= 0.3x weighted_centroid's and median
<= 3 mm at each level). Then the speed of `sphere` on 20 boxes of a 640x480 frame, steady state after one
warm-up call (its imports are paid once per process; target >= 30 frames/s).

Run: .venv/bin/python benchmarks/occluded_sphere.py [--frames 12] [--seeds 11,12,13]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _cli(*args: object) -> None:
    subprocess.run(
        [sys.executable, "-m", "calibkit", "-q", *map(str, args)], check=True, capture_output=True
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--seeds", default="11,12,13")
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        print(
            f"{'level':9s} {'seed':>5s} {'n':>4s} {'WC RMSE':>9s} {'sphere RMSE':>12s} {'ratio':>6s} {'sphere median':>14s} {'refused':>8s}"
        )
        for level in ("slight", "moderate", "severe"):
            for seed in map(int, args.seeds.split(",")):
                d, r = root / f"{level}{seed}", root / f"r{level}{seed}"
                _cli("synth", "scene", "--out", d, "--leaves", "tilted", "--occlusion", level, "--frames", args.frames,
                     "--object-size-mm", 70, "--distance-m", "0.3,0.7", "--seed", seed)  # fmt: skip
                _cli(
                    "evaluate",
                    d,
                    "--method",
                    "weighted_centroid,sphere",
                    "--radius-mm",
                    35,
                    "-o",
                    r,
                )
                e = pd.read_csv(r / "errors.csv")
                wc, sp = e[e["method"] == "weighted_centroid"], e[e["method"] == "sphere"]
                rm = lambda x: float(np.sqrt(np.mean(x["err_3d_mm"] ** 2)))  # noqa: E731
                truth = pd.read_csv(d / "truth.csv")
                refused = len(truth) - len(sp)
                print(f"{level:9s} {seed:5d} {len(sp):4d} {rm(wc):9.2f} {rm(sp):12.2f} {rm(sp) / rm(wc):6.3f} "
                      f"{float(np.median(sp['err_3d_mm'])):14.2f} {refused:8d}")  # fmt: skip
        speed(root)


def speed(root: Path) -> None:
    import cv2

    from calibkit.camera import load_camera
    from calibkit.localize import est_sphere

    d = root / "speed"
    _cli("synth", "scene", "--out", d, "--leaves", "tilted", "--occlusion", "moderate", "--frames", 4,
         "--objects", 20, "--object-size-mm", 50, "--distance-m", "0.4,0.9", "--seed", 1)  # fmt: skip
    cam = load_camera(d / "camera.yaml")
    frames = []
    for f in sorted((d / "depth").glob("*.png")):
        depth = cv2.imread(str(f), cv2.IMREAD_UNCHANGED).astype(float) * 0.001
        depth[depth == 0] = np.nan
        boxes = pd_boxes(d, f.stem, cam.size)
        frames.append((depth, boxes))
    n_boxes = sum(len(b) for _, b in frames)
    est_sphere(cam, frames[0][0], frames[0][1][0], radius_m=0.025)  # imports (once per process)
    t0 = time.perf_counter()
    reps = 5
    for _ in range(reps):
        for depth, boxes in frames:
            for b in boxes:
                est_sphere(cam, depth, b, radius_m=0.025)
    dt = (time.perf_counter() - t0) / reps
    per_box = dt / n_boxes
    print(
        f"sphere: {1000 * per_box:.2f} ms per box -> {1 / (20 * per_box):.0f} frames/s at 20 boxes per frame (target >= 30)"
    )


def pd_boxes(d: Path, stem: str, size: tuple[int, int]) -> list[list[float]]:
    W, H = size
    out = []
    for line in (d / "labels" / f"{stem}.txt").read_text().split("\n"):
        if line.strip():
            _, cx, cy, w, h, *_ = map(float, line.split())
            out.append([(cx - w / 2) * W, (cy - h / 2) * H, (cx + w / 2) * W, (cy + h / 2) * H])
    return out


if __name__ == "__main__":
    main()
