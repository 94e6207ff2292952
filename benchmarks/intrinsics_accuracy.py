"""Intrinsics accuracy: calibkit vs the plain OpenCV pipelines on the same rendered images.

Baselines (same images, same process):
  * OpenCV sample pipeline: findChessboardCorners + cornerSubPix((5,5), (EPS+COUNT, 30, 0.1))
    + calibrateCamera (flags 0), as in OpenCV's samples/python/calibrate.py;
  * findChessboardCornersSB (EXHAUSTIVE | ACCURACY) + calibrateCamera (flags 0).
calibkit: detect_images + calibrate with default options.

Sets (calibkit.synthetic presets, seeded): "clean" (720p camera, good views), "hard"
(wide-angle lens needing k3, 3 defocused views, glare on 3, 6 boards partly out of frame,
cluttered scenes) and "photo" (the clean views as a camera delivers them: random defocus,
motion blur, vignetting, shot and read noise, JPEG). The figure is the mean |error| of fx, fy, cx, cy against the truth (px),
averaged over the seeds, with the paired difference and its standard error (on clean sets
every pipeline is at the noise floor, so the ratio alone is noisy), and the RMS distance of
each pipeline's corners from the rendered truth. Targets: clean and photo <= 1.0x the
better OpenCV pipeline, hard <= 0.5x.

Run: .venv/bin/python benchmarks/intrinsics_accuracy.py [--seeds N]  (default 24 clean sets,
12 hard: at the noise floor 12 clean sets leave the ratio uncertain by about ±0.15 (paired
SE 0.02-0.03 px on errors of 0.2 px), and OpenCV's failures on hard sets are heavy-tailed;
~10 min)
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


def corner_rms(cam: CameraModel, truth: dict, pts: dict[str, np.ndarray]) -> float:
    """RMS distance (px) of detected corners from the true projections (nearest true corner)."""
    from scipy.spatial import cKDTree

    T = {v["name"]: np.array(v["T_cam_target"]) for v in truth["views"]}
    P = np.zeros((54, 3))
    P[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 0.025
    d = []
    for name, c in pts.items():
        Tm = T[name]
        d.append(cKDTree(cam.project(P @ Tm[:3, :3].T + Tm[:3, 3])).query(c)[0])
    return float(np.sqrt(np.mean(np.concatenate(d) ** 2))) if d else float("nan")


def opencv_pipeline(files: list[Path], sb: bool) -> tuple[np.ndarray | None, dict[str, np.ndarray]]:
    objp = np.zeros((54, 3), np.float32)
    objp[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 0.025
    obj, img, size = [], [], None
    found: dict[str, np.ndarray] = {}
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
            found[f.stem] = c.reshape(-1, 2).astype(float)
    if len(obj) < 3:
        return None, found
    _, K, _, _, _ = cv2.calibrateCamera(obj, img, size, None, None)
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2]]), found


SIGMAS: list[np.ndarray] = []  # calibkit's reported 1σ of fx, fy, cx, cy, per set


def calibkit_pipeline(files: list[Path]) -> tuple[np.ndarray | None, dict[str, np.ndarray]]:
    det = detect_images(files, SPEC)
    found = {v.name: v.image_points for v in det.views if len(v.image_points)}
    if det.image_size is None:
        return None, found
    try:
        res = calibrate(det.views, det.image_size)
    except CalibkitError:
        return None, found
    SIGMAS.append(np.array([res.std[k] for k in ("fx", "fy", "cx", "cy")]))
    # the corners calibkit used: without the views and corners its outlier rejection removed
    for v in res.rejected_views:
        found.pop(v["name"], None)
    bad: dict[str, set[int]] = {}
    for c in res.rejected_corners:
        bad.setdefault(c["view"], set()).add(int(c["id"]))
    for v in det.views:
        if v.name in found and v.name in bad:
            found[v.name] = v.image_points[~np.isin(v.ids, list(bad[v.name]))]
    return res.params[:4].copy(), found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=0, help="sets per preset (0: 24 clean, 12 others)")
    ap.add_argument("--presets", default="clean,hard,photo")
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    for preset in args.presets.split(","):
        errs: dict[str, list[float]] = {"opencv_classic": [], "opencv_sb": [], "calibkit": []}
        crms: dict[str, list[float]] = {k: [] for k in errs}
        signed: dict[str, list[np.ndarray]] = {k: [] for k in errs}
        t0 = time.perf_counter()
        n_sets = args.seeds or (24 if preset == "clean" else 12)
        for seed in range(n_sets):
            with tempfile.TemporaryDirectory() as d:
                truth = make_intrinsics_dataset(
                    d, SPEC, np.random.default_rng(100 + seed), preset=preset
                )
                cam = CameraModel.from_dict(truth["camera"])
                t = np.array([cam.fx, cam.fy, cam.cx, cam.cy])
                files = list_images(Path(d) / "images")
                for name in errs:
                    est, found = (
                        calibkit_pipeline(files)
                        if name == "calibkit"
                        else opencv_pipeline(files, sb=name == "opencv_sb")
                    )
                    crms[name].append(corner_rms(cam, truth, found))
                    signed[name].append(est - t if est is not None else np.full(4, np.nan))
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
            f"{preset}: mean |error| of fx, fy, cx, cy over {n_sets} sets ({time.perf_counter() - t0:.0f} s)"
        )
        for k, v in mean.items():
            print(
                f"  {k:15s} {v:8.3f} px   (failed sets: {failed[k]}; corners vs rendered truth: "
                f"RMS {np.nanmean(crms[k]):.4f} px over the corners each pipeline used)"
            )
        for k, v in signed.items():
            a = np.array(v)
            m, se = np.nanmean(a, axis=0), np.nanstd(a, axis=0, ddof=1) / np.sqrt(len(a))
            print(
                f"  {k:15s} signed error (bias) fx fy cx cy: "
                + "  ".join(f"{mm:+.3f}±{ss:.3f}" for mm, ss in zip(m, se, strict=True))
            )
        # Is calibkit's reported σ honest? error / σ should have spread 1, 95 % within ±2.
        ok = [i for i, e in enumerate(signed["calibkit"]) if np.all(np.isfinite(e))]
        z = (
            np.array([signed["calibkit"][i] for i in ok])
            / np.array(SIGMAS[-len(signed["calibkit"]) :])[ok]
        )
        print(
            f"  calibkit error / its reported 1σ: spread {z.std():.2f} (honest: 1), "
            f"{100 * np.mean(np.abs(z) < 3):.0f} % within 3σ, max {np.abs(z).max():.2f}"
        )
        # paired differences: is calibkit's error different from the best OpenCV pipeline's?
        bk = "opencv_classic" if mean["opencv_classic"] <= mean["opencv_sb"] else "opencv_sb"
        dlt = np.array(errs["calibkit"]) - np.array(errs[bk])
        dlt = dlt[np.isfinite(dlt)]
        if len(dlt) > 1:
            print(
                f"  paired difference calibkit - {bk}: {dlt.mean():+.3f} ± {dlt.std(ddof=1) / np.sqrt(len(dlt)):.3f} px (mean ± SE)"
            )
        target = 0.5 if preset == "hard" else 1.0
        ratio = mean["calibkit"] / best
        print(
            f"  ratio calibkit / best OpenCV = {ratio:.2f}  (target <= {target:.1f}: {'PASS' if ratio <= target else 'FAIL'})"
        )


if __name__ == "__main__":
    main()
