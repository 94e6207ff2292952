"""Hand-eye accuracy (pose input): calibkit's default (azb) vs every OpenCV method, same data.

For each noise regime of `calibkit synth handeye` ("camera-noise": precise arm, noisy board
poses; "robot-noise": the reverse) and 15 / 30 stations, --sets seeded noisy sets are
generated; every method solves each set; the median translation (mm) and rotation (deg)
error of X against the truth is printed, with calibkit's ratio to the best OpenCV method.
Target (pose input): calibkit's median translation error <= 0.8x the best OpenCV method's.
Then: 2 of 15 stations corrupted (5 deg / 20 mm): calibkit's error vs its clean error
(target <= 1.5x); the time to solve 30 stations next to OpenCV's; and image input
(board corners through a 720p camera; OpenCV methods get PnP board poses from the same
noisy corners): calibkit's reprojection refinement vs the best OpenCV method, target
<= 0.6x where corner noise dominates (a precise arm) and <= 1.05x where robot noise does.

Run: .venv/bin/python benchmarks/handeye_accuracy.py [--sets 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from calibkit.geometry import make_transform, matrix_from_rotvec, transform_distance
from calibkit.handeye import OPENCV_METHODS, Station, calibrate_handeye
from calibkit.synthetic import HANDEYE_REGIMES, synth_handeye_stations


def corrupt(stations: list[Station], rng: np.random.Generator, k: int) -> list[Station]:
    out = list(stations)
    for i in rng.choice(len(out), size=k, replace=False):
        axis = rng.normal(size=3)
        d = rng.normal(size=3)
        D = make_transform(
            matrix_from_rotvec(np.radians(5) * axis / np.linalg.norm(axis)),
            0.020 * d / np.linalg.norm(d),
        )
        s = out[i]
        out[i] = Station(s.id, s.T_base_ee @ D, s.T_cam_target)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=100)
    ap.add_argument("--image-sets", type=int, default=30)
    ap.add_argument("--skip-pose", action="store_true")
    ap.add_argument("--setup", default="eye-in-hand", choices=["eye-in-hand", "eye-to-hand"])
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    if not args.skip_pose:
        pose_input(args)
    image_input(args)


def image_input(args: argparse.Namespace) -> None:
    from calibkit.synthetic import INTRINSICS_PRESETS, synth_handeye_corners
    from calibkit.targets import TargetSpec

    cam = INTRINSICS_PRESETS["clean"].camera
    spec = TargetSpec(type="checkerboard", name="cb", inner_corners=(9, 6), square_size_m=0.025)
    regimes = {
        "corner-noise (precise arm)": ((0.005, 0.05), 0.5, 0.6),
        "robot-noise": ((0.1, 1.0), 0.1, 1.05),
    }
    for regime, (rn, px, target) in regimes.items():
        for n in (15, 30):
            err = {m: [] for m in ["refine", *OPENCV_METHODS]}
            for seed in range(args.image_sets):
                st, corners, truth = synth_handeye_corners(
                    args.setup,
                    n,
                    np.random.default_rng(30_000 + seed),
                    cam,
                    spec,
                    robot_noise=rn,
                    pixel_noise=px,
                )
                for m in err:
                    r = calibrate_handeye(
                        st,
                        setup=args.setup,
                        method=m,
                        corners=corners,
                        camera=cam,
                        verify=False,
                        reject_outliers=False,
                    )
                    err[m].append(transform_distance(r.X, truth["X"]))
            med = {m: np.median(np.array(v), axis=0) for m, v in err.items()}
            best = min(OPENCV_METHODS, key=lambda m: med[m][0])
            print(
                f"image input, {regime}: corners {px} px, robot {rn[0]} deg / {rn[1]} mm; {n} stations, {args.image_sets} sets"
            )
            for m, v in med.items():
                print(f"  {m:11s} {v[0]:7.3f} mm  {v[1]:7.4f} deg")
            ratio = med["refine"][0] / med[best][0]
            print(
                f"  calibkit refine / best OpenCV ({best}) translation: {ratio:.2f} (target <= {target}: {'PASS' if ratio <= target else 'FAIL'})"
            )


def pose_input(args: argparse.Namespace) -> None:
    methods = ["azb", *OPENCV_METHODS]
    for regime, nz in HANDEYE_REGIMES.items():
        for n in (15, 30):
            err = {m: [] for m in methods}
            for seed in range(args.sets):
                st, truth = synth_handeye_stations(
                    args.setup,
                    n,
                    np.random.default_rng(10_000 + seed),
                    robot_noise=nz["robot"],
                    camera_noise=nz["camera"],
                )
                for m in methods:
                    r = calibrate_handeye(
                        st, setup=args.setup, method=m, verify=False, reject_outliers=False
                    )
                    err[m].append(transform_distance(r.X, truth["X"]))
            med = {m: np.median(np.array(v), axis=0) for m, v in err.items()}
            best = min(OPENCV_METHODS, key=lambda m: med[m][0])
            print(f"{regime}, {n} stations, {args.sets} sets ({args.setup}): median |error| of X")
            for m in methods:
                print(f"  {m:11s} {med[m][0]:7.3f} mm  {med[m][1]:7.4f} deg")
            ratio = med["azb"][0] / med[best][0]
            print(
                f"  calibkit azb / best OpenCV ({best}) translation: {ratio:.2f} (target <= 0.8: {'PASS' if ratio <= 0.8 else 'FAIL'}); rotation: {med['azb'][1] / min(med[m][1] for m in OPENCV_METHODS):.2f}"
            )
    # Robustness: 2 of 15 corrupted.
    nz = HANDEYE_REGIMES["camera-noise"]
    clean, bad = [], []
    for seed in range(min(args.sets, 50)):
        rng = np.random.default_rng(20_000 + seed)
        st, truth = synth_handeye_stations(
            args.setup, 15, rng, robot_noise=nz["robot"], camera_noise=nz["camera"]
        )
        clean.append(
            transform_distance(calibrate_handeye(st, setup=args.setup, verify=False).X, truth["X"])[
                0
            ]
        )
        bad.append(
            transform_distance(
                calibrate_handeye(corrupt(st, rng, 2), setup=args.setup, verify=False).X, truth["X"]
            )[0]
        )
    r = np.median(bad) / np.median(clean)
    print(
        f"2 of 15 stations corrupted (5 deg / 20 mm): median error {np.median(bad):.3f} mm vs clean {np.median(clean):.3f} mm: {r:.2f}x (target <= 1.5: {'PASS' if r <= 1.5 else 'FAIL'})"
    )
    # Speed: 30 stations.
    st, _ = synth_handeye_stations(
        args.setup, 30, np.random.default_rng(1), robot_noise=nz["robot"], camera_noise=nz["camera"]
    )
    t0 = time.perf_counter()
    calibrate_handeye(st, setup=args.setup, verify=False)
    t_ck = time.perf_counter() - t0
    t0 = time.perf_counter()
    calibrate_handeye(st, setup=args.setup, method="park", verify=False, reject_outliers=False)
    t_cv = time.perf_counter() - t0
    print(
        f"30 stations, solve + refine (pose input): calibkit {t_ck:.3f} s (target < 1 s), OpenCV Park {t_cv:.3f} s"
    )


if __name__ == "__main__":
    main()
