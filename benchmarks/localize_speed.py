"""Localisation speed: frames per second for each estimator, one core.

640x480 depth frames from `calibkit synth scene` style rendering, 20 boxes of about
60x60 px per frame. Baseline: a straightforward per-pixel Python implementation of the
weighted centroid (loops over the box's pixels), run on the same boxes.
Targets (one core): weighted_centroid >= 200 frames/s, sphere (calibkit's) >= 30 frames/s.
Then the whole process as a user runs it: `calibkit localize --method weighted_centroid`
on --files-frames 16-bit depth PNGs (mm) with YOLO label files of the same 20 boxes —
decode, estimate, write the CSV — in-process after a warm-up run (interpreter start and
imports are paid once per run, not per frame). Target >= 150 frames/s.

Run: .venv/bin/python benchmarks/localize_speed.py [--frames 30]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from threadpoolctl import threadpool_limits

from calibkit.localize import ESTIMATORS, estimate, weighted_centroid_many
from calibkit.synthetic import SCENE_CAMERA, render_scene_frame

CAM = SCENE_CAMERA


def python_weighted_centroid(
    depth: np.ndarray, box: np.ndarray, kappa: float = 0.025
) -> tuple[float, float, float] | None:
    x0, y0, x1, y1 = (int(v) for v in box)
    uc, vc = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    sigma = (box[2] - box[0]) / 4
    vals = []
    for v in range(y0, y1):
        for u in range(x0, x1):
            z = float(depth[v, u])
            if z == z and z > 0:
                vals.append(z)
    if not vals:
        return None
    vals.sort()
    dbar = vals[len(vals) // 2]
    sw = sx = sy = sz = 0.0
    fx, fy, cx, cy = CAM.fx, CAM.fy, CAM.cx, CAM.cy
    for v in range(y0, y1):
        for u in range(x0, x1):
            z = float(depth[v, u])
            if not (z == z and z > 0):
                continue
            w = math.exp(-((u - uc) ** 2 + (v - vc) ** 2) / (2 * sigma * sigma)) * math.exp(
                -abs(z - dbar) / kappa
            )
            sw += w
            sx += w * (u - cx) / fx * z
            sy += w * (v - cy) / fy * z
            sz += w * z
    return sx / sw, sy / sw, sz / sw


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--files-frames", type=int, default=200)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    frames = []
    for _ in range(args.frames):
        fr = render_scene_frame(CAM, rng, n_objects=6, occlusion="moderate")
        # 20 boxes of ~60x60 px per frame: the object boxes, padded with boxes around them.
        boxes = [b for b in fr["boxes"] if np.all(np.isfinite(b))]
        while len(boxes) < 20:
            c = rng.uniform([40, 40], [600, 440])
            boxes.append(np.array([c[0] - 30, c[1] - 30, c[0] + 30, c[1] + 30]))
        frames.append((fr["depth_m"], boxes[:20]))
    print(__doc__.split("\n\n")[0])
    with threadpool_limits(1):
        for m in ESTIMATORS:
            t0 = time.perf_counter()
            for depth, boxes in frames:
                for b in boxes:
                    estimate(m, CAM, depth, b, radius_m=0.0375)
            dt = time.perf_counter() - t0
            print(
                f"  {m:18s} {args.frames / dt:8.1f} frames/s  ({20 * args.frames / dt:8.0f} boxes/s)"
            )
            if m == "weighted_centroid":
                t_wc = dt
        boxes_arr = [np.array(boxes, dtype=float) for _, boxes in frames]
        t0 = time.perf_counter()
        for (depth, _), arr in zip(frames, boxes_arr, strict=True):
            weighted_centroid_many(CAM, depth, arr)
        dt = time.perf_counter() - t0
        print(
            f"  weighted_centroid, a frame's boxes at once (as calibkit localize runs it): "
            f"{args.frames / dt:8.1f} frames/s (target >= 200: {'PASS' if args.frames / dt >= 200 else 'MISS'})"
        )
        n = max(3, args.frames // 10)
        t0 = time.perf_counter()
        for depth, boxes in frames[:n]:
            for b in boxes:
                python_weighted_centroid(depth, b)
        t_py = (time.perf_counter() - t0) * args.frames / n
    print(
        f"  per-pixel Python weighted centroid: {args.frames / t_py:8.1f} frames/s; calibkit is {t_py / t_wc:.0f}x faster"
    )
    whole_process(frames, args.files_frames)


def whole_process(frames: list, n: int) -> None:
    """`calibkit localize` on n frames written as PNG + YOLO labels (the rendered frames
    reused in turn), timed in-process after a warm-up on 5 frames."""
    import tempfile
    from pathlib import Path

    import cv2

    from calibkit.camera import save_camera
    from calibkit.cli.main import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        save_camera(root / "camera.yaml", CAM)
        for sub in ("depth", "labels", "warm_depth", "warm_labels"):
            (root / sub).mkdir()
        W, H = CAM.size
        for k in range(n):
            depth, boxes = frames[k % len(frames)]
            raw = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
            lines = [
                f"0 {(b[0] + b[2]) / 2 / W:.6f} {(b[1] + b[3]) / 2 / H:.6f} {(b[2] - b[0]) / W:.6f} {(b[3] - b[1]) / H:.6f}"
                for b in boxes
            ]
            for d, lab in (
                (("depth", "labels"), ("warm_depth", "warm_labels"))
                if k < 5
                else (("depth", "labels"),)
            ):
                cv2.imwrite(str(root / d / f"f{k:05d}.png"), raw)
                (root / lab / f"f{k:05d}.txt").write_text("\n".join(lines) + "\n")

        def run(d: str, lab: str, out: str) -> None:
            code = cli(["-q", "localize", "--camera", str(root / "camera.yaml"), "--depth", str(root / d),
                        "--boxes", str(root / lab), "--method", "weighted_centroid", "-o", str(root / out)])  # fmt: skip
            assert code == 0

        run("warm_depth", "warm_labels", "warm.csv")
        rates = []
        for _ in range(3):
            t0 = time.perf_counter()
            run("depth", "labels", "points.csv")
            rates.append(n / (time.perf_counter() - t0))
    med = sorted(rates)[1]
    print(
        f"  whole process (calibkit localize, {n} PNG frames x 20 boxes, decode + estimate + write): "
        f"{med:6.1f} frames/s, median of 3 ({min(rates):.0f}-{max(rates):.0f}) (target >= 150: {'PASS' if med >= 150 else 'MISS'})"
    )


if __name__ == "__main__":
    main()
