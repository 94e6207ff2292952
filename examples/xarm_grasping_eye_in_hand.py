"""Grasping with a UFactory xArm: an RGB-D camera on the flange (eye-in-hand), objects
(40 mm blocks) detected as boxes, each box carried pixel → camera → tool (the gripper's
TCP) → robot base, and the base-frame positions compared with the truth.

Paper: "Object Detection Method for Grasping Robot Based on Improved YOLOv5" (the title as
printed; eye-in-hand, pixel → camera → tool → base, a D415). Its journal and DOI
could not be confirmed from the sources available offline; they are left out rather than
guessed.

What runs (calibkit CLI only, synthetic data configured like the paper's setup):
  1. a 640×480 RealSense-class camera file (fx 621.55, fy 612.07, cx 308.19, cy 239.92 px);
  2. ``synth handeye --setup eye-in-hand --images --robot xarm6`` (ChArUco 7×5,
     robot-noise regime, the xArm 6's joint logs), ``handeye --joints --robot xarm6
     --images``: T_ee_cam;
  3. ``synth scene --eye-in-hand --mount --shape box --object-size-mm 40``: blocks on
     the table seen from the flange camera at each robot pose;
  4. ``localize --handeye --robot-poses --tool-offset 0,0,172``: every box in the
     camera, TCP (172 mm along the flange z, the xArm gripper's TCP) and base frames;
  5. ``evaluate --handeye``: the base-frame errors per axis.

Printed: the chain of the first located block (pixel, camera, tool, base) and the
base-frame error per axis (MAE, RMSE, max, bias) for the box-centre depth (the
paper's) and the median of the central half of the box.

    python examples/xarm_grasping_eye_in_hand.py [--quick] [--out DIR] [--seed N]
"""

from __future__ import annotations

from _cli import bias, calibkit, parse_args, rows, table, transform_error, write_camera, yaml_matrix


def main() -> None:
    a = parse_args("xarm", __doc__)
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    stations, frames = (8, 4) if a.quick else (15, 24)
    cam = write_camera(out / "camera.yaml", size=(640, 480), K=(621.55, 612.07, 308.19, 239.92))
    he = out / "handeye_data"
    calibkit("synth", "handeye", "--setup", "eye-in-hand", "--images", "--robot", "xarm6", "--camera", cam, "--stations", stations,
             "--regime", "robot-noise", "--seed", a.seed, "--out", he, "--force")  # fmt: skip
    res = out / "handeye.yaml"
    calibkit("handeye", "--setup", "eye-in-hand", "--joints", he / "joints.csv", "--robot", "xarm6", "--images", he / "images",
             "--camera", cam, "--target", he / "target.yaml", "-o", res, "--force")  # fmt: skip
    dt, dr = transform_error(
        yaml_matrix(res, "T_ee_cam"), yaml_matrix(he / "truth.yaml", "T_ee_cam")
    )
    print(f"\nT_ee_cam against the truth: {dt:.2f} mm, {dr:.3f} deg")
    scene = out / "blocks"
    calibkit("synth", "scene", "--eye-in-hand", "--mount", he / "truth.yaml", "--camera", cam, "--shape", "box",
             "--object-size-mm", 40, "--frames", frames, "--occlusion", "none", "--distance-m", "0.35,0.6",
             "--seed", a.seed, "--out", scene, "--force")  # fmt: skip
    pts = out / "blocks.csv"
    calibkit("localize", "--camera", cam, "--depth", scene / "depth", "--boxes", scene / "labels", "--handeye", res,
             "--robot-poses", scene / "robot_poses.csv", "--tool-offset", "0,0,172", "--method", "center", "-o", pts)  # fmt: skip
    r = next(x for x in rows(pts) if x["status"] == "ok")
    mm = lambda k: 1000 * float(r[k])  # noqa: E731
    table(
        f"The chain of one block ({r['frame']}, box {r['box']}, depth at the box centre)",
        ["frame", "x", "y", "z", "unit"],
        [["pixel (box centre)", r["box_u_px"], r["box_v_px"], "", "px"],
         ["camera", mm("x_cam_m"), mm("y_cam_m"), mm("z_cam_m"), "mm"],
         ["tool (TCP)", mm("x_tool_m"), mm("y_tool_m"), mm("z_tool_m"), "mm"],
         ["base", mm("x_base_m"), mm("y_base_m"), mm("z_base_m"), "mm"]],
    )  # fmt: skip
    rep = out / "blocks_report"
    calibkit(
        "evaluate",
        scene,
        "--handeye",
        res,
        "--method",
        "center,roi_median",
        "--truth",
        "own",
        "-o",
        rep,
        "--force",
    )
    m = {(x["method"], x["axis"]): x for x in rows(rep / "metrics.csv") if x["occlusion"] == "all"}
    table(
        "Block localisation in the robot base frame (visible surface point)",
        ["method", "axis", "n", "MAE mm", "RMSE mm", "max mm", "bias mm"],
        [[meth, ax, m[meth, ax]["n"], float(m[meth, ax]["mae_mm"]), float(m[meth, ax]["rmse_mm"]),
          float(m[meth, ax]["max_abs_mm"]), bias(m[meth, ax])]
         for meth in ("center", "roi_median") for ax in ("x", "y", "z", "3d")],
    )  # fmt: skip
    print(f"\nreport: {rep / 'report.html'}")


if __name__ == "__main__":
    main()
