"""``calibkit localize`` and ``calibkit synth scene``."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from calibkit.cli._options import (
    Choice,
    Command,
    Real,
    box_filter,
    box_filter_options,
    estimator_options,
    estimator_params,
    force_option,
)


@click.command(
    cls=Command,
    legacy_flags={"--depth-scale": "--depth-scale-m-per-unit", "--min-valid": "--min-valid-ratio"},
    epilog="""\b
Examples:
  calibkit localize --camera cam.yaml --depth scene/depth --boxes scene/labels -o points.csv
  calibkit localize --camera cam.yaml --depth scene/depth --rgb scene/rgb -o points.csv  # colour detector
  calibkit localize --camera cam.yaml --depth scene/depth --boxes scene/boxes.csv --method weighted_centroid -o p.csv
  calibkit localize ... --handeye handeye.yaml --robot-poses robot.csv -o points.csv   # eye-in-hand: base frame
  calibkit localize ... --handeye he.yaml --robot-poses robot.csv --tool-offset 0,0,150 -o p.csv  # + TCP frame
""",
)
@click.option(
    "--camera", "camera_path", required=True, type=click.Path(dir_okay=False, path_type=Path)
)
@click.option(
    "--depth",
    "depth_spec",
    required=True,
    type=click.Path(path_type=Path),
    help="Depth image or folder (file stem = frame).",
)
@click.option(
    "--boxes",
    "boxes_spec",
    type=click.Path(path_type=Path),
    help="Folder of YOLO label files (stem = frame) or a CSV frame,class,x0,y0,x1,y1.",
)
@click.option(
    "--rgb",
    "rgb_spec",
    type=click.Path(path_type=Path),
    help="Instead of --boxes: colour images (stem = frame) run through the built-in colour detector (red objects).",
)
@click.option(
    "--depth-scale-m-per-unit",
    "depth_scale",
    type=Real(min=0, min_open=True),
    default=0.001,
    show_default=True,
    help="Metres per unit of uint16 depth (RealSense default 0.001).",
)
@click.option(
    "--method",
    type=Choice(
        ["center", "median", "roi_median", "weighted_centroid", "sphere"],
        aliases={"centre": "center"},
    ),
    default="sphere",
    show_default=True,
)
@click.option(
    "--radius-mm",
    "--object-radius-mm",
    "radius_mm",
    type=Real(min=0, min_open=True, max=1000),
    default=37.5,
    show_default=True,
    help="Object radius prior for --method sphere (the fit holds within ±30 % of the true radius).",
)
@click.option(
    "--min-valid-ratio",
    "min_valid",
    type=Real(0, 1),
    default=0.3,
    show_default=True,
    help="Reject boxes with less valid depth than this fraction (median, roi_median, weighted_centroid).",
)
@click.option(
    "--handeye",
    "handeye_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Hand-eye result: base-frame coordinates.",
)
@click.option(
    "--robot-poses",
    type=click.Path(dir_okay=False, path_type=Path),
    help="T_base_ee per frame (eye-in-hand), ids = frame stems.",
)
@click.option(
    "--tool-offset",
    metavar="FILE|X,Y,Z",
    help="TCP of the tool: a YAML with T_ee_tool (matrix, or translation_m + quaternion_xyzw) or "
    "x,y,z in mm along the flange axes; adds x_tool_m, y_tool_m, z_tool_m (the object in the TCP frame "
    "at capture time). Needs --handeye and --robot-poses.",
)
@click.option("-o", "--out", required=True, type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--rerun",
    "rerun_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write a Rerun recording (.rrd) of the points (and camera poses).",
)
@estimator_options
@box_filter_options
@click.pass_obj
def localize(
    obj,
    camera_path,
    depth_spec,
    boxes_spec,
    depth_scale,
    method,
    radius_mm,
    min_valid,
    handeye_path,
    robot_poses,
    out,
    rerun_path,
    rgb_spec,
    tool_offset,
    sigma_frac,
    kappa_mm,
    depth_reference,
    roi_shrink,
    min_confidence,
    min_area_px,
    max_depth_m,
) -> None:
    """Locate every detected box in 3D: camera frame, and the robot base frame when a
    hand-eye result is given. Boxes without enough depth, or outside the image, become
    rejected rows with their reason."""
    from calibkit.render.files import write_points_csv
    from calibkit.render.text import localize_lines
    from calibkit.workflows import localize_from_files

    tool_file = (
        tool_offset
        if tool_offset and Path(tool_offset).suffix.lower() in (".yaml", ".yml")
        else None
    )
    plan = obj.outputs(
        [camera_path, depth_spec, boxes_spec, rgb_spec, handeye_path, robot_poses, tool_file]
    )
    plan.file(out)
    plan.file(rerun_path, suffixes=(".rrd",), what="Rerun recordings")
    result = localize_from_files(
        camera_path, depth_spec, boxes=boxes_spec, rgb=rgb_spec, method=method,
        depth_scale_m_per_unit=depth_scale, radius_m=radius_mm / 1000, min_valid_ratio=min_valid,
        handeye=handeye_path, robot_poses=robot_poses, tool_offset=tool_offset,
        box_filter=box_filter(min_confidence, min_area_px, max_depth_m),
        estimator=estimator_params(sigma_frac, kappa_mm, depth_reference, roi_shrink),
    )  # fmt: skip
    with plan.writing() as outs:
        write_points_csv(outs.path(out), result)
        if rerun_path is not None:
            from calibkit.render.rerun import record_localization

            record_localization(outs.path(rerun_path), result)
    obj.summary(localize_lines(result, out=out))


@click.command(
    "scene",
    cls=Command,
    legacy_flags={"--duration": "--duration-s", "--imu-clock-offset": "--imu-clock-offset-s"},
    epilog="""\b
Examples:
  calibkit synth scene --out data/scene
  calibkit synth scene --out data/severe --frames 30 --occlusion severe --seed 2
  calibkit synth scene --out data/eih --eye-in-hand    # + robot_poses.csv, base-frame truth
  calibkit synth scene --out data/blocks --eye-to-hand --shape box --object-size-mm 40 --camera d435.yaml
  calibkit synth scene --out data/holes --object-size-mm 45 --depth-holes severe
  calibkit synth scene --out data/vib --vibration severe --duration-s 5    # RGB-D stream + imu.csv
  calibkit synth scene --out data/long --vibration moderate --duration-s 600 --points-only
""",
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--frames", type=click.IntRange(1, 10000), default=12, show_default=True)
@click.option(
    "--occlusion",
    type=click.Choice(["mixed", "none", "slight", "moderate", "severe"]),
    default="mixed",
    show_default=True,
)
@click.option(
    "--objects", type=click.IntRange(1, 20), default=4, show_default=True, help="Objects per frame."
)
@click.option(
    "--eye-in-hand",
    is_flag=True,
    help="Also write robot poses (robot_poses.csv), the true T_ee_cam and base-frame truth.",
)
@click.option(
    "--eye-to-hand",
    is_flag=True,
    help="A fixed camera: write the true T_base_cam (handeye_truth.yaml) and base-frame truth.",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera to render through (default: a 640x480 RealSense-class RGB-D camera).",
)
@click.option(
    "--shape",
    type=click.Choice(["sphere", "ellipsoid", "box"]),
    default="sphere",
    show_default=True,
    help="Objects: fruit (sphere), elongated fruit (ellipsoid) or grasping blocks (box).",
)
@click.option(
    "--object-size-mm",
    type=Real(min=5, max=500),
    help="Object diameter (a box: its longest edge), ±10 %; of a rendered --vibration "
    "stream's fruit ±5 % (the radii in vibration.yaml)  [default: 60-90 mm; streams 60-84 mm].",
)
@click.option(
    "--depth-holes",
    type=click.Choice(["none", "light", "realistic", "severe"]),
    default="light",
    show_default=True,
    help="Invalid depth as RGB-D sensors make it: random pixels, bands at depth edges, "
    "missing patches, dark or specular objects with little depth.",
)
@click.option(
    "--mount",
    "mount_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The true camera mount (T_ee_cam with --eye-in-hand, T_base_cam with --eye-to-hand) "
    "from a hand-eye file, e.g. the truth.yaml of synth handeye: rehearse calibration and "
    "localisation on the same hardware.",
)
@click.option(
    "--distance-m",
    metavar="MIN,MAX",
    help="Camera-to-object distance range, m  [default: 0.4,1.0].",
)
@click.option(
    "--leaves",
    type=click.Choice(["disc", "tilted"]),
    default="disc",
    show_default=True,
    help="Occluders: fronto-parallel discs the size of the object, or tilted planar leaves "
    "(1.0-1.4x the object, 0.1-0.3 rad tilt, one or two in front, sometimes one behind).",
)
@click.option(
    "--touching",
    type=Real(min=0, max=1),
    default=0.0,
    show_default=True,
    help="Share of the fruit put against another one (touching, beside or a little behind it).",
)
@click.option(
    "--trials",
    type=click.IntRange(1, 100),
    default=1,
    show_default=True,
    help="Render every scene this many times: the same objects and camera, new sensor noise and "
    "depth holes (frames frame_NNN_tK; truth.csv names each object's target and trial).",
)
@click.option(
    "--vibration",
    type=click.Choice(["slight", "moderate", "severe"]),
    help="A stream instead: static fruit seen from a vibrating eye-in-hand camera at --fps, with a --imu-hz IMU (imu.csv).",
)
@click.option(
    "--duration-s",
    "duration",
    type=Real(min=0, min_open=True),
    default=10.0,
    show_default=True,
    help="Stream length, s (--vibration).",
)
@click.option(
    "--fps",
    type=Real(min=0, min_open=True),
    default=30.0,
    show_default=True,
    help="Frame rate (--vibration).",
)
@click.option(
    "--imu-hz",
    type=Real(min=0, min_open=True),
    default=200.0,
    show_default=True,
    help="IMU rate (--vibration).",
)
@click.option(
    "--imu-clock-offset-s",
    "imu_clock_offset",
    type=Real(-3600, 3600),
    default=0.0,
    show_default=True,
    help="IMU timestamps = true time − this, s (--vibration).",
)
@click.option(
    "--points-only",
    is_flag=True,
    help="With --vibration: write points.csv (localisation output) instead of rendering RGB-D frames.",
)
@click.option(
    "--no-attitude",
    is_flag=True,
    help="With --vibration: the IMU CSV has no attitude columns (fuse integrates the gyro).",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@force_option
@click.pass_obj
def synth_scene(
    obj,
    out_dir,
    frames,
    occlusion,
    objects,
    eye_in_hand,
    eye_to_hand,
    camera_path,
    shape,
    object_size_mm,
    depth_holes,
    mount_path,
    distance_m,
    leaves,
    touching,
    trials,
    vibration,
    duration,
    fps,
    imu_hz,
    imu_clock_offset,
    points_only,
    no_attitude,
    seed,
    force,
) -> None:
    """RGB-D frames of objects behind occluders, with centre and surface truth; or, with
    --vibration, a stream from a vibrating camera with an IMU."""
    from calibkit.workflows import synth_scene_dataset

    info = synth_scene_dataset(
        out_dir, np.random.default_rng(seed), frames=frames, occlusion=occlusion, objects=objects,
        setup="eye-in-hand" if eye_in_hand else "eye-to-hand" if eye_to_hand else None,
        both_setups=eye_in_hand and eye_to_hand, camera=camera_path, shape=shape,
        object_size_mm=object_size_mm, depth_holes=depth_holes, mount=mount_path, distance_m=distance_m, leaves=leaves, touching=touching, trials=trials, vibration=vibration,
        duration_s=duration, fps=fps, imu_hz=imu_hz, imu_clock_offset_s=imu_clock_offset,
        points_only=points_only, no_attitude=no_attitude, force=force,
        provenance=obj.provenance([camera_path, mount_path]),
    )  # fmt: skip
    if vibration is not None:
        obj.summary([
            f"wrote a {vibration} vibration stream: {info['frames']} frames, {info['targets']} targets, "
            f"{info['imu_samples']} IMU samples to {out_dir}"
        ])  # fmt: skip
        return
    reps = f" ({frames} scenes × {trials} trials)" if trials > 1 else ""
    obj.summary(
        [
            f"wrote {info['frames']} frames{reps} with {info['objects']} objects to {out_dir} (truth in truth.csv)"
        ]
    )
