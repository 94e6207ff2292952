"""End-to-end speed: `calibkit intrinsics` vs a plain OpenCV script, whole processes.

Baseline: a Python script doing what a hand-written calibration does — for each image
findChessboardCorners + cornerSubPix, then calibrateCamera, and write K and dist
(serial, no checks). calibkit additionally chooses each image's sub-pixel window,
measures blur, rejects outliers, weights views by their noise, computes covariances,
5-fold cross-validation, coverage, a model check, and writes the full camera file;
detection runs in parallel threads. The machine's load moves both figures by ±10 %:
use --repeat 11 for a ratio to ±0.05.

Two sets of 20 images of 1280x720 rendered by `calibkit synth intrinsics`: "clean"
(flat background, fast detection) and "clutter" (cluttered scene, detection costs as in
real images). The commands run --repeat times each, interleaved, after a discarded warm-up
run; the median wall time is reported. Target: calibkit <= 1.5x the plain script.

Run: .venv/bin/python benchmarks/intrinsics_speed.py [--repeat 11]
"""

from __future__ import annotations

import argparse
import os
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


def walls(cmds: dict[str, list[str]], repeat: int) -> dict[str, list[float]]:
    """Wall times of each command, run interleaved (a drift in the machine's load hits
    all of them alike) after one discarded warm-up run each (page cache, .pyc files)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    times: dict[str, list[float]] = {k: [] for k in cmds}
    for i in range(repeat + 1):
        for name, cmd in cmds.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            if i:
                times[name].append(time.perf_counter() - t0)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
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
            ck = [
                *calibkit,
                "intrinsics",
                "--target",
                str(REPO / "targets" / "checkerboard_9x6_25mm.yaml"),
                "--images",
                str(data / "images"),
                "-o",
                str(Path(d) / "cam.yaml"),
            ]
            t = walls(
                {
                    "plain": [
                        sys.executable,
                        str(script),
                        str(data / "images"),
                        str(Path(d) / "cv.yml"),
                    ],
                    "calibkit": ck,
                    "calibkit -j 1": [*ck, "-j", "1"],
                },
                args.repeat,
            )
            med = {k: statistics.median(v) for k, v in t.items()}
            print(f"{preset}: 20 images 1280x720, median (min) of {args.repeat} interleaved runs")
            print(
                f"  plain OpenCV script:               {med['plain']:6.2f} s ({min(t['plain']):.2f})"
            )
            for name, label in (("calibkit", "all cores"), ("calibkit -j 1", "-j 1")):
                ratio = med[name] / med["plain"]
                target = "  (target <= 1.5)" if name == "calibkit" else ""
                print(
                    f"  calibkit intrinsics ({label + '):':<11}{med[name]:8.2f} s ({min(t[name]):.2f})   ratio {ratio:.2f}{target}"
                )


if __name__ == "__main__":
    main()
