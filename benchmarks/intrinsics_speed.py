"""End-to-end speed: `calibkit intrinsics` vs a plain OpenCV script, whole processes.

Baseline: a Python script doing what a hand-written calibration does — for each image
findChessboardCorners + cornerSubPix, then calibrateCamera (cv2.fisheye.calibrate for the
fisheye sets), and write K and dist (serial, no checks). calibkit additionally chooses each
image's sub-pixel window, measures blur, searches partial boards where the classic
detector fails, rejects outliers, weights views by their noise, computes covariances,
5-fold cross-validation, coverage, a model check, and writes the full camera file;
detection runs in parallel threads. The machine's load moves both figures by ±10 %: use
--repeat 11 for a ratio to ±0.05.

Sets (issue 19 item 4), each calibrated by both:

- ``720p-clean``, ``720p-clutter``: 20 images of 1280x720, 9x6 board, rendered by
  `calibkit synth intrinsics` (flat background / cluttered scene);
- ``1928x1208``: 30 images of 1928x1208 with a 28x17 board (the industrial-camera case);
- ``fisheye-800x503``: 30 rendered images of an 800x503 Kannala-Brandt camera, cluttered;
- ``720p-photo``, ``1928x1208-photo``: the same views as a camera delivers them (the
  ``photo`` preset: random defocus and motion blur, vignetting, shot and read noise,
  JPEG 75-95): the real-photo case, where the classic corners are noisier and calibkit
  adds the sector detector on the board's box;
- ``wrong-board``: ``1928x1208-photo`` with a 9x6 spec for its 28x17 board: the time to
  refuse (target <= 5 s);
- ``ros_fisheye_mono`` (real, when ../shared/datasets is present): 24 images 800x503,
  8x6 board — images nobody here rendered.

CPU seconds (user + system of the process and its children) are printed beside wall.

The commands run --repeat times each, interleaved, after a discarded warm-up run; the
median wall time is reported. Target: calibkit <= 1.5x the plain script on every set.
Where findChessboardCorners misses boards (the rendered fisheye set) calibkit's default
also searches them with the sector detector and as partial boards, and uses more views
than the plain script; `--detector classic` is the like-for-like run (the same views):
both are printed, each with the views it used.

Run: .venv/bin/python benchmarks/intrinsics_speed.py [--repeat 5] [--sets 1928x1208,...]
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

from _sets import CAMERA_1928, CAMERA_FISHEYE, checkerboard_yaml

PLAIN = """
import sys, glob, cv2, numpy as np
folder, out, cols, rows, sq, model = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), sys.argv[6]
files = sorted(glob.glob(folder + '/*.png') + glob.glob(folder + '/*.jpg'))
objp = np.zeros((cols * rows, 3), np.float64); objp[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * sq
obj, img = [], []
for f in files:
    g = cv2.imread(f, cv2.IMREAD_GRAYSCALE)
    ok, c = cv2.findChessboardCorners(g, (cols, rows))
    if ok:
        c = cv2.cornerSubPix(g, c, (5, 5), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 0.1))
        obj.append(objp.reshape(1, -1, 3)); img.append(c.reshape(1, -1, 2).astype(np.float64))
if model == 'fisheye':
    flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
    rms, K, D, _, _ = cv2.fisheye.calibrate(obj, img, g.shape[::-1], None, None, flags=flags)
else:
    rms, K, D, _, _ = cv2.calibrateCamera(obj, img, g.shape[::-1], None, None)
print(len(obj))
fs = cv2.FileStorage(out, cv2.FILE_STORAGE_WRITE); fs.write('camera_matrix', K); fs.write('dist', D); fs.release()
"""

REPO = Path(__file__).resolve().parents[1]
SHARED_FISHEYE = REPO.parent / "shared" / "datasets" / "ros_fisheye_mono" / "images"

#: name -> (preset, camera yaml or None, board (cols, rows, square m), views, model)
SETS: dict[str, tuple[str, str | None, tuple[int, int, float], int, str]] = {
    "720p-clean": ("clean", None, (9, 6, 0.025), 20, "plumb_bob"),
    "720p-clutter": ("clutter", None, (9, 6, 0.025), 20, "plumb_bob"),
    "1928x1208": ("clutter", CAMERA_1928, (28, 17, 0.010), 30, "plumb_bob"),
    "fisheye-800x503": ("clutter", CAMERA_FISHEYE, (9, 6, 0.025), 30, "fisheye"),
    "720p-photo": ("photo", None, (9, 6, 0.025), 20, "plumb_bob"),
    "1928x1208-photo": ("photo", CAMERA_1928, (28, 17, 0.010), 30, "plumb_bob"),
}


def walls(
    cmds: dict[str, list[str]], repeat: int
) -> tuple[dict[str, list[float]], dict[str, list[float]], dict[str, str]]:
    """Wall and CPU times (user + system of the child) of each command, run interleaved
    (a drift in the machine's load hits all of them alike) after one discarded warm-up
    run each (page cache, .pyc files); and each command's last output. A command may
    fail (the wrong-board case exits 2)."""
    import resource

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    times: dict[str, list[float]] = {k: [] for k in cmds}
    cpu: dict[str, list[float]] = {k: [] for k in cmds}
    out: dict[str, str] = {}
    for i in range(repeat + 1):
        for name, cmd in cmds.items():
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            p = subprocess.run(cmd, capture_output=True, text=True, env=env)
            wall = time.perf_counter() - t0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            if p.returncode not in (0, 2):
                raise SystemExit(f"{name} failed: {p.stderr[-500:]}")
            if i:
                times[name].append(wall)
                cpu[name].append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
            out[name] = p.stdout + p.stderr
    return times, cpu, out


def views(camera_file: Path) -> int:
    """Views a calibkit camera file says the calibration used."""
    import yaml

    return int(yaml.safe_load(camera_file.read_text())["n_views"])


def prepare(
    name: str, d: Path, calibkit: list[str]
) -> tuple[Path, Path, str, tuple[int, int, float]]:
    """Render set ``name`` under ``d``: (image folder, target file, model, board)."""
    preset, camera, board, views, model = SETS[name]
    target = d / f"{name}_target.yaml"
    target.write_text(checkerboard_yaml(*board))
    cmd = [*calibkit, "synth", "intrinsics", "--out", str(d / name), "--preset", preset]
    cmd += ["--views", str(views), "--seed", "1", "--target", str(target)]
    if camera:
        cam = d / f"{name}_camera.yaml"
        cam.write_text(camera)
        cmd += ["--camera", str(cam)]
    subprocess.run(cmd, check=True)
    return d / name / "images", target, model, board


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sets", default=",".join([*SETS, "wrong-board", "ros_fisheye_mono"]))
    args = ap.parse_args()
    calibkit = [sys.executable, "-m", "calibkit.cli.main", "--quiet"]
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        script = d / "plain.py"
        script.write_text(PLAIN)
        for name in args.sets.split(","):
            if name == "wrong-board":
                images, _, _, _ = prepare("1928x1208-photo", d, calibkit)
                wrong = d / "wrong_target.yaml"
                wrong.write_text(checkerboard_yaml(9, 6, 0.010))
                cmd = [*calibkit, "intrinsics", "--target", str(wrong), "--images", str(images)]
                t, c, out = walls({"wrong": [*cmd, "-o", str(d / "w.yaml")]}, args.repeat)
                print(f"wrong-board (28x17 board, 9x6 spec), {len(list(images.iterdir()))} images:")
                print(
                    f"  refused in {statistics.median(t['wrong']):.2f} s wall, "
                    f"{statistics.median(c['wrong']):.2f} s CPU (target <= 5 s): {out['wrong'].strip()[:160]}"
                )
                continue
            if name == "ros_fisheye_mono":
                if not SHARED_FISHEYE.is_dir():
                    print("ros_fisheye_mono: skipped (../shared/datasets absent)")
                    continue
                images, target, model, board = (
                    SHARED_FISHEYE,
                    d / "fm_target.yaml",
                    "fisheye",
                    (8, 6, 0.108),
                )
                target.write_text(checkerboard_yaml(*board))
            elif name in SETS and (d / name).is_dir():
                images, target, model, board = (
                    d / name / "images",
                    d / f"{name}_target.yaml",
                    SETS[name][4],
                    SETS[name][2],
                )
            else:
                images, target, model, board = prepare(name, d, calibkit)
            ck = [*calibkit, "intrinsics", "--target", str(target), "--images", str(images)]
            ck += ["--model", model]
            plain = [sys.executable, str(script), str(images), str(d / "cv.yml")]
            plain += [str(board[0]), str(board[1]), str(board[2]), model]
            cmds = {
                "plain": plain,
                "calibkit": [*ck, "-o", str(d / "calibkit.yaml")],
                "classic": [*ck, "--detector", "classic", "-o", str(d / "classic.yaml")],
            }
            t, c, out = walls(cmds, args.repeat)
            med = {k: statistics.median(v) for k, v in t.items()}
            mcpu = {k: statistics.median(v) for k, v in c.items()}
            n_img = len([p for p in images.iterdir() if p.suffix in (".png", ".jpg")])
            print(
                f"{name}: {n_img} images, median (min) of {args.repeat} interleaved runs, wall / CPU"
            )
            print(
                f"  plain OpenCV script:  {med['plain']:6.2f} s ({min(t['plain']):.2f}) / {mcpu['plain']:6.2f} s CPU, "
                f"{out['plain'].strip()} views used"
            )
            for key, label in (("calibkit", "default"), ("classic", "--detector classic")):
                print(
                    f"  calibkit {label + ':':<20}{med[key]:6.2f} s ({min(t[key]):.2f}) / {mcpu[key]:6.2f} s CPU"
                    f"   ratio wall {med[key] / med['plain']:.2f}, CPU {mcpu[key] / mcpu['plain']:.2f}"
                    f"  (target <= 1.5), {views(d / f'{key}.yaml')} views used"
                )


if __name__ == "__main__":
    main()
