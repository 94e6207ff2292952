"""End-to-end speed: `calibkit intrinsics` vs a plain OpenCV script, whole processes.

Baseline: a Python script doing what a hand-written calibration does — for each image
findChessboardCorners + cornerSubPix, then calibrateCamera, and write K and dist
(serial, no checks). calibkit additionally rejects outliers, computes covariances,
5-fold cross-validation, coverage, a model check, and writes the full camera file;
detection runs in parallel threads.

Two sets of 20 images of 1280x720 rendered by `calibkit synth intrinsics`: "clean"
(flat background, fast detection) and "clutter" (cluttered scene, detection costs as in
real images). Each command runs --repeat times; the median wall time is reported.
Target: calibkit <= 1.5x the plain script.

Run: .venv/bin/python benchmarks/intrinsics_speed.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PLAIN = """
import sys, glob, cv2, numpy as np
files = sorted(glob.glob(sys.argv[1] + '/*.png'))
objp = np.zeros((54, 3), np.float32); objp[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 0.025
obj, img = [], []
for f in files:
    g = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
    ok, c = cv2.findChessboardCorners(g, (9, 6))
    if ok:
        c = cv2.cornerSubPix(g, c, (5, 5), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.1))
        obj.append(objp); img.append(c)
rms, K, D, _, _ = cv2.calibrateCamera(obj, img, g.shape[::-1], None, None)
fs = cv2.FileStorage(sys.argv[2], cv2.FILE_STORAGE_WRITE); fs.write('camera_matrix', K); fs.write('dist', D); fs.release()
"""

REPO = Path(__file__).resolve().parents[1]


def wall(cmd: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    calibkit = [sys.executable, "-m", "calibkit.cli.main", "--quiet"]
    with tempfile.TemporaryDirectory() as d:
        script = Path(d) / "plain.py"
        script.write_text(PLAIN)
        for preset in ("clean", "clutter"):
            data = Path(d) / preset
            subprocess.run(
                [
                    *calibkit,
                    "synth",
                    "intrinsics",
                    "--out",
                    str(data),
                    "--preset",
                    preset,
                    "--views",
                    "20",
                    "--seed",
                    "1",
                ],
                check=True,
            )
            t_plain = wall(
                [sys.executable, str(script), str(data / "images"), str(Path(d) / "cv.yml")],
                args.repeat,
            )
            t_ck = wall(
                [
                    *calibkit,
                    "intrinsics",
                    "--target",
                    str(REPO / "targets" / "checkerboard_9x6_25mm.yaml"),
                    "--images",
                    str(data / "images"),
                    "-o",
                    str(Path(d) / "cam.yaml"),
                ],
                args.repeat,
            )
            t_ck1 = wall(
                [
                    *calibkit,
                    "intrinsics",
                    "--target",
                    str(REPO / "targets" / "checkerboard_9x6_25mm.yaml"),
                    "--images",
                    str(data / "images"),
                    "-o",
                    str(Path(d) / "cam.yaml"),
                    "-j",
                    "1",
                ],
                args.repeat,
            )
            print(f"{preset}: 20 images 1280x720, median of {args.repeat}")
            print(f"  plain OpenCV script:               {t_plain:6.2f} s")
            print(
                f"  calibkit intrinsics (all cores):   {t_ck:6.2f} s   ratio {t_ck / t_plain:.2f} (target <= 1.5)"
            )
            print(
                f"  calibkit intrinsics (-j 1):        {t_ck1:6.2f} s   ratio {t_ck1 / t_plain:.2f}"
            )


if __name__ == "__main__":
    main()
