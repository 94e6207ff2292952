"""Hand-eye speed from images (issue 19 item 3): `calibkit handeye --images` (detection, board
poses, the robust screen, the joint solve, the reprojection refinement, leave-one-out) against
the plain OpenCV pipeline on the same images — CharucoDetector.detectBoard, solvePnP,
calibrateHandEye (Tsai) — both in the same process after a warm-up run.

Data: `calibkit synth handeye --images --robot ur5e` (ChArUco 7x5, 1280x720), --stations
stations. Target: calibkit <= 2x the plain pipeline.

Run: .venv/bin/python benchmarks/handeye_images_speed.py [--stations 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import cv2

from calibkit.camera import load_camera
from calibkit.cli.main import main as cli
from calibkit.io import read_poses_csv


def plain(d: Path) -> None:
    """What a hand-written script does: detect, PnP, calibrateHandEye."""
    cam = load_camera(d / "camera.yaml")
    board = cv2.aruco.CharucoBoard(
        (7, 5), 0.04, 0.03, cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_5X5_100)
    )
    det = cv2.aruco.CharucoDetector(board)
    robot = read_poses_csv(d / "robot_poses.csv")
    by_id = dict(zip(robot.ids or (), robot.T, strict=True))
    Rg, tg, Rc, tc = [], [], [], []
    for f in sorted((d / "images").glob("*.png")):
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        corners, ids, _, _ = det.detectBoard(img)
        if ids is None or len(ids) < 6 or f.stem not in by_id:
            continue
        obj, imgp = board.matchImagePoints(corners, ids)
        ok, rv, tv = cv2.solvePnP(obj, imgp, cam.K, cam.dist)
        if not ok:
            continue
        T = by_id[f.stem]
        Rg.append(T[:3, :3])
        tg.append(T[:3, 3:4])
        Rc.append(cv2.Rodrigues(rv)[0])
        tc.append(tv)
    cv2.calibrateHandEye(Rg, tg, Rc, tc, method=cv2.CALIB_HAND_EYE_TSAI)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stations", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(__doc__.split("\n\n")[0])
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "he"
        assert cli(["-q", "synth", "handeye", "--setup", "eye-in-hand", "--images", "--robot", "ur5e",
                    "--stations", str(args.stations), "--out", str(d), "--seed", "2"]) == 0  # fmt: skip
        argv = ["-q", "handeye", "--setup", "eye-in-hand", "--robot-poses", str(d / "robot_poses.csv"),
                "--images", str(d / "images"), "--camera", str(d / "camera.yaml"), "--target", str(d / "target.yaml")]  # fmt: skip
        assert cli([*argv, "-o", str(d / "warm.yaml")]) == 0
        plain(d)
        t_ck, t_cv = [], []
        for k in range(args.repeat):
            t0 = time.perf_counter()
            assert cli([*argv, "-o", str(d / f"he{k}.yaml")]) == 0
            t_ck.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            plain(d)
            t_cv.append(time.perf_counter() - t0)
    a, b = statistics.median(t_ck), statistics.median(t_cv)
    print(f"  {args.stations} stations: calibkit handeye --images {a:.2f} s, plain OpenCV pipeline {b:.2f} s "
          f"-> ratio {a / b:.2f} (target <= 2: {'PASS' if a / b <= 2 else 'MISS'})")  # fmt: skip


if __name__ == "__main__":
    main()
