"""Strawberry picking on a vibrating platform: strawberries (≈ 45 mm) located with the
weighted 3D centroid (σ × κ tuned on a grid), then a stream from a vibrating
eye-in-hand camera fused with its IMU — attitude compensation, an IMU-weighted sliding
window (α = exp(−λδ)), a Kalman filter — and the errors grouped by motion intensity δ
(slight < 0.8 ≤ moderate < 2.0 ≤ severe) with the relative error, as the paper's Table 5.

Paper: "Research on Three-Dimensional Positioning Method for Automatic Strawberry
Fruit Picking Based on Vision–IMU Fusion", Agriculture 2026, 16(8), 893,
https://doi.org/10.3390/agriculture16080893

What runs (calibkit CLI only, synthetic data configured like the paper's setup):
  1. ``synth scene --object-size-mm 45 --depth-holes realistic``: RGB-D frames of
     strawberries behind leaves, all occlusion levels;
  2. ``evaluate --method weighted_centroid --sweep sigma_frac=…,kappa_mm=…``: the 3D
     RMSE over the σ × κ grid and its optimum (the paper tunes the two this way);
  3. for each vibration level: ``synth scene --vibration LEVEL --points-only`` (a
     stream with camera 30 fps, IMU 200 Hz); the paper's cascade first, ``fuse --weights
     published --filter-input window`` (the α-weighted plain window, its output into the
     Kalman filter), then calibkit's ``fuse`` (noise-model weights, robust window, the
     filter on the frames), both ``--truth --object-size-mm 45``.

Printed: the σ × κ optimum; per vibration level the 3D MAE of every stage with the
relative error (% of 45 mm); per motion-intensity bin the rows and the final stage's
MAE / RMSE / relative error.

    python examples/strawberry_vision_imu.py [--quick] [--out DIR] [--seed N]
"""

from __future__ import annotations

from _cli import calibkit, parse_args, rows, table


def main() -> None:
    a = parse_args("strawberry", __doc__)
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    frames, duration, sweep = (
        (4, 6, "sigma_frac=0.15:0.45:0.15,kappa_mm=10:40:15")
        if a.quick
        else (24, 30, "sigma_frac=0.1:0.6:0.05,kappa_mm=5:50:5")
    )
    scene = out / "strawberries"
    calibkit("synth", "scene", "--object-size-mm", 45, "--depth-holes", "realistic", "--frames", frames,
             "--seed", a.seed, "--out", scene, "--force")  # fmt: skip
    rep = out / "sweep_report"
    said = calibkit("evaluate", scene, "--method", "weighted_centroid", "--truth", "own", "--sweep", sweep,
                    "--object-size-mm", 45, "-o", rep, "--force")  # fmt: skip
    print(next((ln for ln in said.splitlines() if ln.startswith("sweep of")), said.strip()))
    stage_rows, bin_rows, paper_rows = [], [], []
    for level in ("slight", "moderate", "severe"):
        s = out / f"stream_{level}"
        calibkit("synth", "scene", "--vibration", level, "--points-only", "--duration-s", duration,
                 "--seed", a.seed, "--out", s, "--force")  # fmt: skip
        common = ["--points", s / "points.csv", "--imu", s / "imu.csv", "--T-imu-cam", s / "T_imu_cam.yaml",
                  "--handeye", s / "handeye_truth.yaml", "--robot-poses", s / "robot_poses.csv", "--truth",
                  s / "truth.csv", "--object-size-mm", 45, "--force"]  # fmt: skip
        # the paper's cascade: α-weighted plain window, its output into the Kalman filter
        rp = out / f"fuse_{level}_paper"
        calibkit("fuse", *common, "--weights", "published", "--filter-input", "window",
                 "-o", out / f"fused_{level}_paper.csv", "--report", rp)  # fmt: skip
        sp = {x["stage_id"]: x for x in rows(rp / "stages.csv")}
        paper_rows.append([level, *(float(sp[k]["mae_mm"]) for k in ("raw", "imu", "imu-window", "kalman")),
                           float(sp["kalman"]["rmse_mm"]), f"{float(sp['kalman']['rel_mae_pct']):.2f} %"])  # fmt: skip
        r = out / f"fuse_{level}"
        calibkit("fuse", *common, "-o", out / f"fused_{level}.csv", "--report", r)
        st = {x["stage_id"]: x for x in rows(r / "stages.csv")}
        stage_rows.append([level, *(float(st[k]["mae_mm"]) for k in ("raw", "window", "imu", "imu-window", "kalman")),
                           float(st["kalman"]["rmse_mm"]), f"{float(st['kalman']['rel_mae_pct']):.2f} %"])  # fmt: skip
        for b in rows(r / "stages_by_motion.csv"):
            if b["stage_id"] == "kalman" and int(b["n"]):
                bin_rows.append([level, b["motion"], int(b["n"]), float(b["mae_mm"]), float(b["rmse_mm"]),
                                 f"{float(b['rel_mae_pct']):.2f} %"])  # fmt: skip
    table(
        "Paper's cascade: 3D MAE (mm) per stage (α = exp(-λδ) plain window, its output into the Kalman filter)",
        ["vibration", "raw", "IMU per-frame", "IMU window", "window → Kalman", "Kalman RMSE", "Kalman rel. MAE"],
        paper_rows,
    )  # fmt: skip
    table(
        "calibkit: 3D MAE (mm) per fusion stage and vibration level (strawberry 45 mm; noise-model "
        "weights, robust window, Kalman filter on the frames)",
        [
            "vibration",
            "raw",
            "uniform window",
            "IMU per-frame",
            "IMU window",
            "+ Kalman",
            "Kalman RMSE",
            "Kalman rel. MAE",
        ],
        stage_rows,
    )
    table(
        "Final stage (IMU + Kalman) by motion intensity δ",
        ["stream", "motion", "rows", "MAE mm", "RMSE mm", "rel. MAE"],
        bin_rows,
    )
    print(f"\nreports: {rep / 'report.html'}, {out / 'fuse_severe' / 'report.html'}")


if __name__ == "__main__":
    main()
