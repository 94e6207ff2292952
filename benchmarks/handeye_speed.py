"""Hand-eye speed from poses (issue 19 item 3): calibkit's default (joint X, Z errors-in-
variables solve with noise-level estimation, the robust station screen and leave-one-out
verification) on 15 and 88 stations, against OpenCV's `calibrateHandEye` (each of its five
methods) and `calibrateRobotWorldHandEye` on the same stations, in the same process,
after one warm-up run (imports are paid once per process).

Sets: `synth_handeye_stations` (eye-in-hand and eye-to-hand), pose noise 0.3° / 2 mm
split at random between robot and board; the 88-station sets are poorly conditioned
(board tilts of 3–15° only, so the rotation axes stay near the vertical), as the public
robot-world sets are. Targets: <= 1 s for 15 stations, <= 10 s for 88.

Run: .venv/bin/python benchmarks/handeye_speed.py [--sets 3] [--seed 7]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from calibkit.handeye import calibrate_handeye
from calibkit.synthetic import synth_handeye_stations

CV_METHODS = {
    "TSAI": cv2.CALIB_HAND_EYE_TSAI,
    "PARK": cv2.CALIB_HAND_EYE_PARK,
    "HORAUD": cv2.CALIB_HAND_EYE_HORAUD,
    "ANDREFF": cv2.CALIB_HAND_EYE_ANDREFF,
    "DANIILIDIS": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


def opencv_all(setup: str, stations: list) -> float:
    """Seconds for OpenCV's five AX=XB methods plus its robot-world solver."""
    Tbe = np.array([s.T_base_ee for s in stations])
    if setup == "eye-to-hand":
        Tbe = np.linalg.inv(Tbe)
    Tct = np.array([s.T_cam_target for s in stations])
    Tw, Tb = np.linalg.inv(Tct), np.linalg.inv(Tbe)

    def split(T: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        return [M[:3, :3].copy() for M in T], [M[:3, 3:4].copy() for M in T]

    (Rg, tg), (Rc, tc), (Rw, tw), (Rb, tb) = split(Tbe), split(Tct), split(Tw), split(Tb)
    t0 = time.perf_counter()
    for m in CV_METHODS.values():
        cv2.calibrateHandEye(Rg, tg, Rc, tc, method=m)
    cv2.calibrateRobotWorldHandEye(Rw, tw, Rb, tb)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    rng = np.random.default_rng(args.seed)
    warm, _ = synth_handeye_stations("eye-in-hand", 10, rng, camera_noise=(0.1, 1.0))
    calibrate_handeye(warm, setup="eye-in-hand")
    opencv_all("eye-in-hand", warm)
    ok = True
    for n, tilt, target in ((15, (5.0, 40.0), 1.0), (88, (3.0, 15.0), 10.0)):
        t_ck, t_cv = [], []
        for k in range(args.sets):
            setup = ("eye-in-hand", "eye-to-hand")[k % 2]
            share = rng.uniform(0, 1)
            st, _ = synth_handeye_stations(
                setup, n, rng, robot_noise=(0.3 * share**0.5, 2.0 * share**0.5),
                camera_noise=(0.3 * (1 - share) ** 0.5, 2.0 * (1 - share) ** 0.5), tilt_deg=tilt,
            )  # fmt: skip
            t0 = time.perf_counter()
            calibrate_handeye(st, setup=setup)
            t_ck.append(time.perf_counter() - t0)
            t_cv.append(opencv_all(setup, st))
        worst = max(t_ck)
        ok &= worst <= target
        print(f"  {n} stations ({args.sets} sets): calibkit default {np.mean(t_ck):.2f} s (worst {worst:.2f} s; "
              f"target <= {target:g} s: {'PASS' if worst <= target else 'MISS'}); OpenCV's 6 solvers "
              f"{1000 * np.mean(t_cv):.1f} ms -> ratio {np.mean(t_ck) / np.mean(t_cv):.0f}x "
              "(calibkit also estimates the noise, screens stations and verifies leave-one-out)")  # fmt: skip
    print(f"Target: {'PASS' if ok else 'MISS'}")


if __name__ == "__main__":
    main()
