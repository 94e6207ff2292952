"""Apple picking: an AUBO C5 arm, a fixed Intel RealSense D435i looking at the tree
(eye-to-hand), a checkerboard on the flange; Tsai–Lenz first, then a least-squares
AX = XB refinement, the result checked on 20 new robot poses; apples (≈ 80 mm) located
after the detector's boxes are filtered (confidence > 0.4, area > 1500 px, depth < 1.5 m).

Paper: "YOLO-CSB: A Model for Real-Time and Accurate Detection and Localization of
Occluded Apples in Complex Orchard Environments", Agronomy 2026, 16(3), 390,
https://doi.org/10.3390/agronomy16030390 (AUBO C5 + D435i, eye-to-hand checkerboard, Tsai
then least squares, 20 verification poses: 2.3 mm / 0.8°).

What runs (calibkit CLI only, synthetic data configured like the paper's setup):
  1. a D435i-class camera file (640×480; the paper's own intrinsics are not used here);
  2. a 9×6 inner-corner checkerboard with 30 mm squares, mounted on the flange;
  3. ``synth handeye --setup eye-to-hand --images --robot aubo_c5 --verify-stations 20``:
     15 calibration stations and 20 new ones of the same rig within the C5's reach, with
     the arm's joint logs (robot-noise regime: 0.1° per joint);
  4. ``handeye --joints --robot aubo_c5 --method tsai`` and ``--method lsq`` on the 15;
  5. ``handeye verify`` of each result on the 20 new stations (their joint logs);
  6. ``synth scene --eye-to-hand --mount``: apples seen by the same fixed camera;
     ``evaluate --min-confidence 0.4 --min-area-px 1500 --max-depth-m 1.5 --method
     median,sphere --truth own``: the paper's estimator first (the median depth of the
     box, a box with less than 30 % valid depth rejected: the visible surface), then
     calibkit's sphere fit (the apple's centre), each against the point it estimates.
     The paper's localisation table is not transcribed here.

Printed: per method the error of T_base_cam against the truth and the verification
errors (mean, RMS, max; mm and degrees); the apple localisation per axis as the paper
tabulates it (mean, std and max of the absolute error).

    python examples/apple_picking_aubo_c5.py [--quick] [--out DIR] [--seed N]
"""

from __future__ import annotations

# numpy through _cli, which first checks this Python has calibkit (one line, not a traceback)
from _cli import calibkit, np, parse_args, rows, table, transform_error, write_camera, yaml_matrix


def main() -> None:
    a = parse_args("apple", __doc__)
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    stations, verify, frames = (8, 5, 4) if a.quick else (15, 20, 24)
    cam = write_camera(out / "d435i.yaml", size=(640, 480), K=(606.0, 605.5, 322.4, 241.7),
                       dist=(0.02, -0.05, 0.0, 0.0, 0.0))  # fmt: skip
    board = out / "checkerboard_9x6_30mm.yaml"
    board.write_text(
        "kind: target\ntype: checkerboard\nname: checkerboard_9x6_30mm\ninner_corners: [9, 6]\nsquare_size_m: 0.030\n"
    )
    he = out / "handeye_data"
    calibkit("synth", "handeye", "--setup", "eye-to-hand", "--images", "--robot", "aubo_c5", "--camera", cam, "--target", board,
             "--stations", stations, "--verify-stations", verify, "--regime", "robot-noise",
             "--seed", a.seed, "--out", he, "--force")  # fmt: skip
    T_true = yaml_matrix(he / "truth.yaml", "T_base_cam")
    body = []
    for method in ("tsai", "lsq"):
        res = out / f"handeye_{method}.yaml"
        calibkit("handeye", "--setup", "eye-to-hand", "--joints", he / "joints.csv", "--robot", "aubo_c5", "--images",
                 he / "images", "--camera", cam, "--target", board, "--method", method, "-o", res, "--force")  # fmt: skip
        dt, dr = transform_error(yaml_matrix(res, "T_base_cam"), T_true)
        calibkit("handeye", "verify", res, "--joints", he / "verify" / "joints.csv", "--robot", "aubo_c5", "--images",
                 he / "verify" / "images", "--camera", cam, "--target", board, "-o", out / f"verify_{method}.csv")  # fmt: skip
        v = rows(out / f"verify_{method}.csv")
        p = np.array([float(r["position_mm"]) for r in v])
        q = np.array([float(r["rotation_deg"]) for r in v])
        body.append(
            [
                method,
                dt,
                dr,
                len(v),
                p.mean(),
                float(np.sqrt(np.mean(p**2))),
                p.max(),
                q.mean(),
                q.max(),
            ]
        )
    table(
        f"Eye-to-hand calibration (AUBO C5 + D435i, checkerboard): {stations} stations, verified on {verify} new poses",
        [
            "method",
            "T_base_cam err mm",
            "err deg",
            "poses",
            "mean mm",
            "RMS mm",
            "max mm",
            "mean deg",
            "max deg",
        ],
        body,
    )
    scene = out / "apples"
    calibkit("synth", "scene", "--eye-to-hand", "--mount", he / "truth.yaml", "--camera", cam, "--object-size-mm", 80,
             "--frames", frames, "--depth-holes", "realistic", "--seed", a.seed, "--out", scene, "--force")  # fmt: skip
    rep = out / "apple_report"
    calibkit("evaluate", scene, "--handeye", out / "handeye_lsq.yaml", "--method", "median,sphere", "--truth", "own",
             "--radius-mm", 40, "--min-confidence", 0.4, "--min-area-px", 1500, "--max-depth-m", 1.5,
             "--object-size-mm", 80, "-o", rep, "--force")  # fmt: skip
    metrics = rows(rep / "metrics.csv")
    for method, label in (("median", "paper's pipeline: median depth of the box, < 30 % valid rejected; visible surface"),
                          ("sphere", "calibkit: sphere fit, the apple's centre")):  # fmt: skip
        m = {r["axis"]: r for r in metrics if r["occlusion"] == "all" and r["method"] == method}
        table(
            f"Apple localisation in the robot base frame ({label}; boxes: conf > 0.4, area > 1500 px, "
            "depth < 1.5 m)",
            ["axis", "n", "mean |e| mm", "std |e| mm", "max |e| mm", "RMSE mm"],
            [[ax, m[ax]["n"], float(m[ax]["mae_mm"]), float(m[ax]["std_abs_mm"]), float(m[ax]["max_abs_mm"]),
              float(m[ax]["rmse_mm"])] for ax in ("x", "y", "z", "3d")],
        )  # fmt: skip
    located = [r for r in rows(rep / "errors.csv") if r["method"] == "median"]
    print(
        f"(median: {len(located)} boxes located, the rejected ones in the report with the reason. "
        "Unoccluded, the box median sits R(1 - √½) ≈ 12 mm behind the apple's front point; under "
        "occlusion it jumps to the leaf in front. The sphere fit estimates the centre.)"
    )
    print(f"\nreport: {rep / 'report.html'}")


if __name__ == "__main__":
    main()
