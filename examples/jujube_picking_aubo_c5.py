"""Winter-jujube picking: an AUBO C5 arm, a fixed RGB-D camera (eye-to-hand) calibrated
with an ArUco marker grid on the flange, jujubes (≈ 30 mm) located 5 times each at 10
targets, the error reported as the mean absolute error per axis ± its standard error
over the targets.

Paper: "Lightweight SCC-YOLO for Winter Jujube Detection and 3D Localization with
Cross-Platform Deployment Evaluation", Agriculture 2025, 15(19), 2092,
https://doi.org/10.3390/agriculture15192092 (10 targets × 5 trials; mean absolute
error 3.62 / 4.83 / 4.12 mm in x / y / z, SE 1.78 / 1.90 / 1.64 mm, as issue #16 quotes it).

What runs (calibkit CLI only, synthetic data configured like the paper's setup):
  1. a 640×480 RealSense-class camera file (the quoted K: fx 621.55, fy 612.07,
     cx 308.19, cy 239.92 px);
  2. a 4×3 ArUco grid (60 mm markers, 15 mm gaps, DICT_4X4_50) on the flange;
  3. ``synth handeye --setup eye-to-hand --images --robot aubo_c5`` (robot-noise regime,
     joint logs) and ``handeye --joints --robot aubo_c5 --images``: the fixed camera's
     T_base_cam;
  4. ``synth scene --eye-to-hand --mount --trials 5``: 2 scenes × 5 jujubes = 10
     targets at 0.4–0.7 m, each rendered 5 times (new sensor noise and depth holes);
  5. ``evaluate --handeye --method center,sphere --truth own``: per target and trial in
     the base frame; the report's "Repeated trials" table gives mean |e| ± SE over the
     targets. The paper's estimator first: depth at the box centre (``center``, the
     visible surface); then calibkit's sphere fit (the fruit's centre, which a gripper
     needs), each against the point it estimates.

Printed: the hand-eye error against the truth, then per axis the mean absolute error ±
SE over the 10 targets (and the std over targets, the accuracy RMSE and the
repeatability σ), the paper's layout, with the paper's numbers beside the box-centre
rows.

    python examples/jujube_picking_aubo_c5.py [--quick] [--out DIR] [--seed N]
"""

from __future__ import annotations

from _cli import calibkit, parse_args, rows, table, transform_error, write_camera, yaml_matrix

#: the paper's mean absolute error and its SE over the 10 targets (mm)
PAPER = (("x", 3.62, 1.78), ("y", 4.83, 1.90), ("z", 4.12, 1.64))


def main() -> None:
    a = parse_args("jujube", __doc__)
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    stations, trials = (8, 3) if a.quick else (15, 5)
    cam = write_camera(out / "camera.yaml", size=(640, 480), K=(621.55, 612.07, 308.19, 239.92))
    grid = out / "aruco_grid_4x3.yaml"
    grid.write_text(
        "kind: target\ntype: aruco_grid\nname: aruco_grid_4x3_60mm_15mm_4x4_50\nmarkers: [4, 3]\n"
        "marker_size_m: 0.060\nmarker_separation_m: 0.015\ndictionary: DICT_4X4_50\nfirst_id: 0\n"
    )
    he = out / "handeye_data"
    calibkit("synth", "handeye", "--setup", "eye-to-hand", "--images", "--robot", "aubo_c5", "--camera", cam, "--target", grid,
             "--stations", stations, "--regime", "robot-noise", "--seed", a.seed, "--out", he, "--force")  # fmt: skip
    res = out / "handeye.yaml"
    calibkit("handeye", "--setup", "eye-to-hand", "--joints", he / "joints.csv", "--robot", "aubo_c5", "--images", he / "images",
             "--camera", cam, "--target", grid, "-o", res, "--force")  # fmt: skip
    dt, dr = transform_error(
        yaml_matrix(res, "T_base_cam"), yaml_matrix(he / "truth.yaml", "T_base_cam")
    )
    print(f"\nT_base_cam against the truth: {dt:.2f} mm, {dr:.3f} deg")
    scene = out / "jujubes"
    calibkit("synth", "scene", "--eye-to-hand", "--mount", he / "truth.yaml", "--camera", cam, "--object-size-mm", 30,
             "--frames", 2, "--objects", 5, "--trials", trials, "--occlusion", "slight", "--depth-holes", "realistic",
             "--distance-m", "0.4,0.7",
             "--seed", a.seed, "--out", scene, "--force")  # fmt: skip
    rep = out / "jujube_report"
    calibkit("evaluate", scene, "--handeye", res, "--method", "center,sphere", "--truth", "own", "--radius-mm", 15,
             "--object-size-mm", 30, "-o", rep, "--force")  # fmt: skip
    reps = rows(rep / "repeatability.csv")
    for method, label in (("center", "paper's pipeline: depth at the box centre, visible surface"),
                          ("sphere", "calibkit: sphere fit, the fruit's centre")):  # fmt: skip
        r = {x["axis"]: x for x in reps if x["method"] == method}
        n = r["x"]["n_targets"]
        body = [[ax, float(r[ax]["target_mae_mm"]), float(r[ax]["target_mae_se_mm"]),
                 float(r[ax]["target_mae_std_mm"]), float(r[ax]["acc_rmse_mm"]),
                 float(r[ax]["repeat_std_mm"])] for ax in ("x", "y", "z", "3d")]  # fmt: skip
        if method == "center":
            body += [[f"paper {ax}", m, se, "", "", ""] for ax, m, se in PAPER]
        table(
            f"Jujube localisation, {n} targets × {trials} trials, base frame ({label})",
            ["axis", "mean |e| mm", "± SE mm", "std over targets mm", "accuracy RMSE mm",
             "repeatability σ mm"],
            body,
        )  # fmt: skip
    print(f"\nreport: {rep / 'report.html'}")


if __name__ == "__main__":
    main()
