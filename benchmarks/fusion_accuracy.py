"""Fusion accuracy per vibration level: raw per-frame points vs a uniform sliding window vs
the IMU-weighted window (attitude compensation + exp(−λδ) weights) vs IMU + window + Kalman.

Streams from `calibkit synth scene --vibration LEVEL --points-only` (the localisation
stage's output with its noise model: 2 mm σ growing with the motion intensity, 1 %
outliers, 2 % dropped frames), one static target 0.65 m in front of the camera, default
settings of `calibkit fuse`. MAE / STD / RMSE of the 3D base-frame error against the
truth, mean over seeds. Baseline: the raw per-frame points (robot pose only).
Target: every stage better than the one before under moderate and severe vibration.

Then the independently built family of benchmarks/fusion_independent.py (streams with
the effects of issue 18 A, drawn at random; oracle; track count), --independent-seeds per
level.

With --rendered S, also S-second streams of rendered RGB-D frames run through
`calibkit localize` (sphere estimator) first — the whole pipeline.

Run: .venv/bin/python benchmarks/fusion_accuracy.py [--seeds 5] [--duration 60] [--rendered 6]
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from calibkit.evaluate import stage_errors
from calibkit.fusion import STAGES
from calibkit.synthetic import vibration_stage_errors

ORDER = [st.label for st in STAGES if st.id not in ("imu", "smooth")]


def points_run(level: str, seed: int, duration: float, attitude: bool) -> pd.DataFrame:
    return vibration_stage_errors(
        level, np.random.default_rng(seed), duration_s=duration, attitude=attitude
    )


def rendered_run(level: str, seed: int, duration: float) -> pd.DataFrame:
    import yaml

    from calibkit.cli.main import main

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "v"
        assert (
            main(
                [
                    "-q",
                    "synth",
                    "scene",
                    "--out",
                    str(d),
                    "--vibration",
                    level,
                    "--duration",
                    str(duration),
                    "--objects",
                    "3",
                    "--seed",
                    str(seed),
                ]
            )
            == 0
        )
        doc = yaml.safe_load((d / "handeye_truth.yaml").read_text())
        (d / "he.yaml").write_text(
            yaml.safe_dump({"kind": "handeye", "setup": "eye-in-hand", "T_ee_cam": doc["T_ee_cam"]})
        )
        assert (
            main(
                [
                    "-q",
                    "localize",
                    "--camera",
                    str(d / "camera.yaml"),
                    "--depth",
                    str(d / "depth"),
                    "--boxes",
                    str(d / "labels"),
                    "-o",
                    str(d / "p.csv"),
                ]
            )
            == 0
        )
        assert main(["-q", "fuse", "--points", str(d / "p.csv"), "--frames", str(d / "frames.csv"), "--imu", str(d / "imu.csv"),
                     "--T-imu-cam", str(d / "T_imu_cam.yaml"), "--handeye", str(d / "he.yaml"), "--robot-poses", str(d / "robot_poses.csv"),
                     "-o", str(d / "f.csv")]) == 0  # fmt: skip
        return stage_errors(pd.read_csv(d / "f.csv", dtype={"frame": str}), d / "truth.csv")


def table(runs: list[pd.DataFrame]) -> pd.DataFrame:
    return pd.concat(runs).groupby("stage", sort=False)[["mae_mm", "std_mm", "rmse_mm"]].mean()


def show(title: str, t: pd.DataFrame) -> bool:
    print(title)
    for name in [*ORDER, "IMU-compensated per-frame"]:
        if name in t.index:
            r = t.loc[name]
            print(
                f"    {name:<34} MAE {r['mae_mm']:6.2f}  STD {r['std_mm']:6.2f}  RMSE {r['rmse_mm']:6.2f} mm"
            )
    rm = [t.loc[n, "rmse_mm"] for n in ORDER]
    ok = all(a > b for a, b in itertools.pairwise(rm))
    print(f"    each stage better than the one before (RMSE): {'yes' if ok else 'NO'}")
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument(
        "--rendered", type=float, default=0.0, help="seconds of rendered stream per level (0: skip)"
    )
    ap.add_argument(
        "--independent-seeds", type=int, default=4,
        help="seeds per level of the independently built stream family (0: skip)",
    )  # fmt: skip
    args = ap.parse_args()
    print(
        f"Fusion accuracy, {args.seeds} seeds x {args.duration:g} s per level (3D base-frame error vs truth)"
    )
    verdict = {}
    for level in ("slight", "moderate", "severe"):
        for attitude in (True, False):
            t = table([points_run(level, s, args.duration, attitude) for s in range(args.seeds)])
            ok = show(
                f"  {level}, {'IMU attitude' if attitude else 'gyro integrated by calibkit'}:", t
            )
            if level != "slight":
                verdict[(level, attitude)] = ok
        if args.rendered > 0:
            show(
                f"  {level}, rendered RGB-D -> localize (sphere) -> fuse, {args.rendered:g} s:",
                table([rendered_run(level, 1, args.rendered)]),
            )
    print(
        f"Target (moderate and severe, each stage better): {'PASS' if all(verdict.values()) else 'MISS'}"
    )
    if args.independent_seeds > 0:
        import fusion_independent

        print(
            "Independently built streams (benchmarks/fusion_independent.py: moving arm, 3 tones + bursts,"
        )
        print("pivot, jitter, blur noise, 1.5 % outliers, 3 % misses, yaw drift; 5 targets):")
        ok = fusion_independent.report(args.independent_seeds, args.duration)
        print(
            f"Target (each stage better, final <= 1.2x oracle, 5 tracks): {'PASS' if ok else 'MISS'}"
        )


if __name__ == "__main__":
    main()
