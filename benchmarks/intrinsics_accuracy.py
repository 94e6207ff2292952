"""Intrinsics accuracy: calibkit vs the plain OpenCV pipelines on the same rendered images.

Baselines (same images, same process):
  * OpenCV sample pipeline: findChessboardCorners + cornerSubPix((5,5), (EPS+COUNT, 30, 0.1))
    + calibrateCamera (flags 0), as in OpenCV's samples/python/calibrate.py;
  * findChessboardCornersSB (EXHAUSTIVE | ACCURACY) + calibrateCamera (flags 0).
calibkit: detect_images + calibrate with default options.

Sets (calibkit.synthetic presets, seeded): "clean" (720p camera, good views) and "hard"
(wide-angle lens needing k3, 3 defocused views, glare on 3, 6 boards partly out of frame,
cluttered scenes). The figure is the mean |error| of fx, fy, cx, cy against the truth (px),
averaged over the seeds. Targets: clean <= 1.0x the better OpenCV pipeline, hard <= 0.5x.

Run: .venv/bin/python benchmarks/intrinsics_accuracy.py [--seeds 6]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from calibkit.camera import CameraModel
from calibkit.detect import detect_images, list_images
from calibkit.errors import CalibkitError
from calibkit.intrinsics import calibrate
from calibkit.synthetic import make_intrinsics_dataset
from calibkit.targets import TargetSpec

SPEC = TargetSpec(
    type="checkerboard", name="checkerboard_9x6_25mm", inner_corners=(9, 6), square_size_m=0.025
)


def opencv_pipeline(files: list[Path], sb: bool) -> np.ndarray | None:
    objp = np.zeros((54, 3), np.float32)
    objp[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 0.025
    obj, img, size = [], [], None
    for f in files:
        g = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        size = g.shape[::-1]
        if sb:
            ok, c = cv2.findChessboardCornersSB(
                g, (9, 6), flags=cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
            )
        else:
            ok, c = cv2.findChessboardCorners(g, (9, 6))
            if ok:
                c = cv2.cornerSubPix(
                    g,
                    c,
                    (5, 5),
                    (-1, -1),
                    (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.1),
                )
        if ok:
            obj.append(objp)
            img.append(c)
    if len(obj) < 3:
        return None
    _, K, _, _, _ = cv2.calibrateCamera(obj, img, size, None, None)
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]])


def calibkit_pipeline(files: list[Path]) -> np.ndarray | None:
    det = detect_images(files, SPEC)
    if det.image_size is None:
        return None
    try:
        res = calibrate(det.views, det.image_size)
    except CalibkitError:
        return None
    return res.params[:4].copy()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--presets", default="clean,hard")
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    for preset in args.presets.split(","):
        errs: dict[str, list[float]] = {"opencv_classic": [], "opencv_sb": [], "calibkit": []}
        t0 = time.perf_counter()
        for seed in range(args.seeds):
            with tempfile.TemporaryDirectory() as d:
                truth = make_intrinsics_dataset(
                    d, SPEC, np.random.default_rng(100 + seed), preset=preset
                )
                cam = CameraModel.from_dict(truth["camera"])
                t = np.array([cam.fx, cam.fy, cam.cx, cam.cy])
                files = list_images(Path(d) / "images")
                for name in errs:
                    est = (
                        calibkit_pipeline(files)
                        if name == "calibkit"
                        else opencv_pipeline(files, sb=name == "opencv_sb")
                    )
                    errs[name].append(
                        float(np.mean(np.abs(est - t))) if est is not None else float("nan")
                    )
            print(
                f"  {preset} seed {seed}: "
                + ", ".join(f"{k} {v[-1]:.3f}" for k, v in errs.items()),
                flush=True,
            )
        mean = {k: float(np.nanmean(v)) for k, v in errs.items()}
        best = min(mean["opencv_classic"], mean["opencv_sb"])
        failed = {k: int(np.sum(np.isnan(v))) for k, v in errs.items()}
        print(
            f"{preset}: mean |error| of fx, fy, cx, cy over {args.seeds} sets ({time.perf_counter() - t0:.0f} s)"
        )
        for k, v in mean.items():
            print(f"  {k:15s} {v:8.3f} px   (failed sets: {failed[k]})")
        target = 1.0 if preset == "clean" else 0.5
        ratio = mean["calibkit"] / best
        print(
            f"  ratio calibkit / best OpenCV = {ratio:.2f}  (target <= {target:.1f}: {'PASS' if ratio <= target else 'FAIL'})"
        )


if __name__ == "__main__":
    main()
