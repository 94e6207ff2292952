"""Muskmelon pollination: a RealMan RM65-B arm with an Intel RealSense D435 on its
flange (eye-in-hand), a single ArUco marker for the hand-eye calibration, flowers
located from RGB-D and carried into the robot base frame.

Paper: "Design and Optimization of Target Detection and 3D Localization Models for
Intelligent Muskmelon Pollination Robots", Horticulturae 2025, 11(8), 905,
https://doi.org/10.3390/horticulturae11080905

What runs (calibkit CLI only, synthetic data configured like the paper's setup):
  1. a D435 camera file from the intrinsics the paper prints (640×480; fx 621.55,
     fy 612.07, cx 308.19, cy 239.92 px; no distortion printed, so none; the paper
     calibrated them from 28 views, the example types them in);
  The paper's own pipeline first (its Table 7):
  P. ``synth scene`` with 20 unoccluded flowers at 167–952 mm and ``evaluate --method
     center --truth own`` in the camera frame: depth at the box centre, as the paper
     locates a flower; printed in Table 7's layout (each target's actual → predicted
     x, y, z and |Δx| |Δy| |Δz|, then the RMSE row) beside the paper's RMSE row
     (x 0.36, y 1.26, z 3.87 mm);
  Then calibkit's options, labelled so:
  2. a single 4×4_50 ArUco marker (100 mm) spec;
  3. ``synth handeye --images --robot rm65b``: marker images from 15 stations and the
     arm's joint log, the true T_ee_cam beside it;
  4. ``handeye --joints --robot rm65b --images``: the calibration from joints + images;
  5. ``synth scene --eye-in-hand --mount``: flowers (40 mm ellipsoids) behind leaves,
     seen through the same camera on the same (true) mount;
  6. ``evaluate --handeye`` with the calibrated result: flower positions in the base frame.

Printed: the hand-eye result against the truth, and the flower localisation error per
axis in the base frame (mean absolute error, RMSE, max) — the paper's table layout.

    python examples/muskmelon_pollination_rm65b.py [--quick] [--out DIR] [--seed N]
"""

from __future__ import annotations

from pathlib import Path

# numpy through _cli, which first checks this Python has calibkit (one line, not a traceback)
from _cli import (
    bias,
    calibkit,
    np,
    parse_args,
    rows,
    table,
    transform_error,
    write_camera,
    yaml_matrix,
)

#: Table 7's RMSE row (mm): the paper's measured flowers, camera frame
PAPER_RMSE_MM = {"x": 0.36, "y": 1.26, "z": 3.87}


def paper_table_7(out: Path, cam: Path, seed: int, n: int) -> None:
    """The paper's localisation experiment as it ran it: one unoccluded flower per
    frame at 167–952 mm, depth at the box centre (``center``), camera frame."""
    scene = out / "table7_flowers"
    # a few frames more than the table's rows: a box whose centre pixel has no depth is
    # rejected (the paper tabulates located flowers); the footer says how many
    calibkit("synth", "scene", "--camera", cam, "--occlusion", "none", "--objects", 1, "--frames", n + 6,
             "--distance-m", "0.167,0.952", "--shape", "ellipsoid", "--object-size-mm", 40,
             "--seed", seed, "--out", scene, "--force")  # fmt: skip
    rep = out / "table7_report"
    calibkit("evaluate", scene, "--method", "center", "--truth", "own", "-o", rep, "--force")
    located = [r for r in rows(rep / "errors.csv") if r["method"] == "center"]
    e = located[:n]
    body = []
    for k, r in enumerate(e, 1):
        t = [float(r[f"true_{c}_mm"]) for c in "xyz"]
        p = [float(r[f"pred_{c}_mm"]) for c in "xyz"]
        body.append([k, *t, *p, *(abs(b - a) for a, b in zip(t, p, strict=True))])
    d = np.array([b[7:] for b in body])
    rmse = np.sqrt(np.mean(d**2, axis=0))
    body.append(["RMSE", "", "", "", "", "", "", *rmse])
    body.append(["paper's RMSE", "", "", "", "", "", "", *PAPER_RMSE_MM.values()])
    table(
        "Table 7 (paper's pipeline: depth at the box centre, camera frame, no occlusion), mm",
        ["no.", "actual x", "actual y", "actual z", "pred. x", "pred. y", "pred. z",
         "|dx|", "|dy|", "|dz|"],
        body,
    )  # fmt: skip
    print(
        f"The first {len(e)} of {len(located)} located flowers ({n + 6} rendered; a box whose "
        "centre pixel has no depth is rejected). The synthetic D435 depth (1.5 mm noise at "
        "1 m, growing with z²) is quieter than the paper's real one: z is the sensor's."
    )


def main() -> None:
    a = parse_args("muskmelon", __doc__)
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    stations, frames = (8, 4) if a.quick else (15, 24)
    cam = write_camera(out / "d435.yaml", size=(640, 480), K=(621.55, 612.07, 308.19, 239.92))
    paper_table_7(out, cam, a.seed, 10 if a.quick else 20)
    marker = out / "aruco_100mm.yaml"
    marker.write_text(
        "kind: target\ntype: aruco_marker\nname: aruco_100mm_4x4_50_id0\n"
        "marker_size_m: 0.100\ndictionary: DICT_4X4_50\nmarker_id: 0\n"
    )
    he = out / "handeye_data"
    calibkit("synth", "handeye", "--setup", "eye-in-hand", "--images", "--robot", "rm65b",
             "--camera", cam, "--target", marker, "--stations", stations, "--regime", "robot-noise",
             "--seed", a.seed, "--out", he, "--force")  # fmt: skip
    result = out / "handeye.yaml"
    calibkit("handeye", "--setup", "eye-in-hand", "--joints", he / "joints.csv", "--robot", "rm65b",
             "--images", he / "images", "--camera", cam, "--target", marker, "-o", result,
             "--report", out / "handeye_report", "--force")  # fmt: skip
    dt, dr = transform_error(
        yaml_matrix(result, "T_ee_cam"), yaml_matrix(he / "truth.yaml", "T_ee_cam")
    )
    X = yaml_matrix(result, "T_ee_cam")
    table(
        "calibkit: hand-eye calibration (eye-in-hand, RM65-B + D435, single ArUco marker)",
        ["quantity", "x", "y", "z", "error vs truth"],
        [["T_ee_cam translation (mm)", *(1000 * X[:3, 3]), f"{dt:.2f} mm"],
         ["rotation error", "", "", "", f"{dr:.3f} deg"]],
    )  # fmt: skip
    scene = out / "flowers"
    calibkit("synth", "scene", "--eye-in-hand", "--mount", he / "truth.yaml", "--camera", cam, "--shape", "ellipsoid",
             "--object-size-mm", 40, "--frames", frames, "--depth-holes", "realistic",
             "--seed", a.seed, "--out", scene, "--force")  # fmt: skip
    rep = out / "flower_report"
    calibkit("evaluate", scene, "--handeye", result, "--method", "weighted_centroid", "--truth", "own",
             "--object-size-mm", 40, "-o", rep, "--force")  # fmt: skip
    m = {
        r["axis"]: r
        for r in rows(rep / "metrics.csv")
        if r["method"] == "weighted_centroid" and r["occlusion"] == "all"
    }
    table(
        "calibkit: flower localisation in the robot base frame (weighted centroid, visible surface)",
        ["axis", "n", "MAE mm", "RMSE mm", "max mm", "bias mm"],
        [[ax, m[ax]["n"], float(m[ax]["mae_mm"]), float(m[ax]["rmse_mm"]), float(m[ax]["max_abs_mm"]),
          bias(m[ax])] for ax in ("x", "y", "z", "3d")],
    )  # fmt: skip
    print(f"\nreports: {out / 'handeye_report' / 'report.html'}, {rep / 'report.html'}")


if __name__ == "__main__":
    main()
