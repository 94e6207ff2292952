"""``calibkit handeye`` and ``calibkit synth handeye``."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from calibkit.errors import DegenerateError, InputError


def board_poses_from_images(
    images: str, camera_path: Path, target_path: Path, *, jobs: int | None = None, progress=None
):
    """Detect the board in each image and solve its pose ``T_cam_target`` (PnP on undistorted
    points, refined by Levenberg–Marquardt). Returns ({stem: T}, [(stem, reason)], camera,
    {stem: BoardCorners})."""
    from calibkit.camera import load_camera, solve_board_pose
    from calibkit.detect import detect_images, list_images
    from calibkit.handeye import BoardCorners
    from calibkit.targets import load_target

    cam = load_camera(camera_path)
    spec = load_target(target_path)
    det = detect_images(list_images(images), spec, n_jobs=jobs, progress=progress)
    poses, failures = {}, [(f.name, f.reason) for f in det.failures]
    corners = {}
    for v in det.views:
        if v.local_ids:
            failures.append(
                (
                    v.name,
                    "only a partial checkerboard (no board pose); use ChArUco for partial views",
                )
            )
            continue
        if v.image_size != cam.size:
            raise InputError(
                f"image {v.name} is {v.image_size[0]}x{v.image_size[1]}, camera {camera_path} is {cam.width}x{cam.height}"
            )
        try:
            poses[v.name] = solve_board_pose(
                cam, v.object_points, v.image_points, square_marker=spec.type == "aruco_marker"
            )
        except DegenerateError as exc:
            failures.append((v.name, str(exc)))
            continue
        corners[v.name] = BoardCorners(object_points=v.object_points, image_points=v.image_points)
    return poses, failures, cam, corners


def match_stations(robot, target: dict, *, robot_source: str, target_source: str):
    """Stations from robot poses (PoseTable) and board poses {id: T}, matched by id."""
    from calibkit.handeye import Station

    if robot.ids is None:
        if len(robot) != len(target):
            raise InputError(
                f"{robot_source} has {len(robot)} poses and no id column, {target_source} gives {len(target)} board poses: add an id column to match stations"
            )
        keys = sorted(target)
        return [
            Station(id=k, T_base_ee=robot.T[i], T_cam_target=target[k]) for i, k in enumerate(keys)
        ]
    rid = list(robot.ids)
    missing_t = [i for i in rid if i not in target]
    extra_t = [k for k in target if k not in rid]
    if extra_t:
        raise InputError(
            f"{target_source}: station(s) {', '.join(sorted(extra_t))} have no robot pose in {robot_source} (ids: {', '.join(rid[:6])}{'…' if len(rid) > 6 else ''})"
        )
    stations = [
        Station(id=i, T_base_ee=robot.T[k], T_cam_target=target[i])
        for k, i in enumerate(rid)
        if i in target
    ]
    return stations, missing_t


@click.command(
    epilog="""\b
Examples:
  calibkit handeye --setup eye-in-hand --robot-poses robot.csv --target-poses board.csv -o handeye.yaml
  calibkit handeye --setup eye-to-hand --robot-poses robot.csv --images shots/ \\
      --camera camera.yaml --target targets/charuco_12x9_30mm_22mm_5x5_100.yaml -o handeye.yaml
  calibkit handeye --setup eye-in-hand --joints joints.csv --robot rm65b --target-poses board.csv -o he.yaml
  calibkit handeye ... --method park        # OpenCV's Park-Martin, for comparison
  calibkit handeye ... --report reports/he --rerun he.rrd
"""
)
@click.option(
    "--setup",
    type=click.Choice(["eye-in-hand", "eye-to-hand"]),
    required=True,
    help="Camera on the flange (eye-in-hand) or fixed (eye-to-hand).",
)
@click.option(
    "--robot-poses",
    type=click.Path(dir_okay=False, path_type=Path),
    help="T_base_ee per station (pose CSV with an id column).",
)
@click.option(
    "--joints",
    "joints_csv",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Joint log (q1_deg…, id) instead of --robot-poses; needs --robot.",
)
@click.option("--robot", "robot_name", help="Robot table for --joints (name or file).")
@click.option(
    "--target-poses",
    type=click.Path(dir_okay=False, path_type=Path),
    help="T_cam_target per station (pose CSV with ids).",
)
@click.option("--images", help="Board images (folder or glob); file stems are the station ids.")
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Camera file (with --images).",
)
@click.option(
    "--target",
    "target_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Target spec (with --images).",
)
@click.option(
    "--method",
    type=click.Choice(
        ["refine", "azb", "lsq", "tsai", "cv-tsai", "park", "horaud", "andreff", "daniilidis"]
    ),
    default=None,
    help="Solver: refine (reprojection of every corner; the default with --images), azb (joint "
    "AX=ZB maximum likelihood; the default with poses), lsq, tsai, or OpenCV's cv-tsai, park, "
    "horaud, andreff, daniilidis.",
)
@click.option(
    "--no-outlier-rejection",
    is_flag=True,
    help="Keep stations that fail the screw-invariant consensus test.",
)
@click.option(
    "-o",
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Result YAML (kind: handeye).",
)
@click.option(
    "--report",
    "report_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write a report folder (Markdown, HTML, residual plots).",
)
@click.option(
    "--rerun",
    "rerun_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write a Rerun recording (.rrd) of base, flange, camera and board frames.",
)
@click.pass_obj
def handeye(
    obj,
    setup,
    robot_poses,
    joints_csv,
    robot_name,
    target_poses,
    images,
    camera_path,
    target_path,
    method,
    no_outlier_rejection,
    out,
    report_dir,
    rerun_path,
) -> None:
    """Hand-eye calibration from robot poses and board poses (or board images).

    eye-in-hand solves T_ee_cam (and the fixed T_base_target); eye-to-hand solves
    T_base_cam (and T_ee_target). Stations are matched by id (image file stem),
    inconsistent stations are excluded and listed, and every station is verified
    by leave-one-out prediction of its board pose.
    """
    from calibkit.handeye import calibrate_handeye
    from calibkit.io import PoseTable, provenance, read_poses_csv, write_yaml

    if (robot_poses is None) == (joints_csv is None):
        raise InputError("give exactly one of --robot-poses or --joints (with --robot)")
    if joints_csv is not None:
        from calibkit.kinematics import load_robot, read_joints_csv

        if not robot_name:
            raise InputError("--joints needs --robot (a shipped name or a table file)")
        r = load_robot(robot_name)
        log = read_joints_csv(joints_csv, n_joints=r.n_joints)
        robot = PoseTable(T=r.fk_many(log.q), ids=log.ids, name="T_base_ee")
        rsrc = str(joints_csv)
    else:
        robot = read_poses_csv(robot_poses, name="T_base_ee")
        rsrc = str(robot_poses)
    failures: list[tuple[str, str]] = []
    corners = camera = None
    if (target_poses is None) == (images is None):
        raise InputError(
            "give exactly one of --target-poses or --images (with --camera and --target)"
        )
    if target_poses is not None:
        tt = read_poses_csv(target_poses, name="T_cam_target")
        if tt.ids is None:
            if robot.ids is not None:
                raise InputError(
                    f"{target_poses} has no id column but {rsrc} has: add ids to match stations"
                )
            target = {f"{i:04d}": T for i, T in enumerate(tt.T)}
            robot = PoseTable(T=robot.T, ids=tuple(sorted(target)), name=robot.name)
        else:
            target = dict(zip(tt.ids, tt.T, strict=True))
        tsrc = str(target_poses)
    else:
        if camera_path is None or target_path is None:
            raise InputError("--images needs --camera and --target")
        target, failures, camera, corners = board_poses_from_images(
            images, camera_path, target_path
        )
        tsrc = str(images)
    matched = match_stations(robot, target, robot_source=rsrc, target_source=tsrc)
    stations, no_board = matched if isinstance(matched, tuple) else (matched, [])
    for i in no_board:
        failures.append(
            (i, "no board pose for this robot pose (board not detected or image missing)")
        )
    try:
        res = calibrate_handeye(
            stations,
            setup=setup,
            method=method,
            reject_outliers=not no_outlier_rejection,
            corners=corners,
            camera=camera,
        )
    except DegenerateError as exc:
        raise DegenerateError(f"{exc} [{len(stations)} matched stations]") from None
    doc = res.to_dict()
    doc["dropped_stations"] = [{"id": i, "reason": r} for i, r in failures]
    doc.update(
        provenance(
            [p for p in (robot_poses, joints_csv, target_poses, camera_path, target_path) if p]
        )
    )
    if rerun_path is not None and rerun_path.suffix != ".rrd":
        raise InputError(f"{rerun_path}: Rerun recordings end in .rrd")
    if report_dir is not None:
        import sys

        from calibkit.io import atomic_dir
        from calibkit.report import handeye_report

        with atomic_dir(report_dir) as tmp:
            handeye_report(res, tmp, command=" ".join(sys.argv))
    if rerun_path is not None:
        from calibkit.rerun_bridge import record_handeye

        record_handeye(rerun_path, res, stations)
    write_yaml(out, doc)
    xn, _zn = res.names
    X = res.X
    from calibkit.geometry import quat_xyzw_from_matrix

    click.echo(f"{setup}: {len(res.station_ids)} stations, method {res.method}")
    click.echo(
        f"  {xn} translation: {', '.join(f'{v * 1000:.2f}' for v in X[:3, 3])} mm"
        + (
            f"  (1σ {', '.join(f'{v:.2f}' for v in res.std_translation_mm)} mm)"
            if res.std_translation_mm
            else ""
        )
    )
    click.echo(
        f"  {xn} quaternion_xyzw: {', '.join(f'{v:.6f}' for v in quat_xyzw_from_matrix(X[:3, :3]))}"
        + (
            f"  (1σ {', '.join(f'{v:.3f}' for v in res.std_rotation_deg)} deg)"
            if res.std_rotation_deg
            else ""
        )
    )
    click.echo(f"  residual RMS: {res.rms_translation_mm:.2f} mm, {res.rms_rotation_deg:.3f} deg")
    v = res.verification
    if v:
        click.echo(
            f"  leave-one-out board pose error: median {v['position_mm']['median']:.2f} mm / {v['rotation_deg']['median']:.3f} deg, max {v['position_mm']['max']:.2f} mm / {v['rotation_deg']['max']:.3f} deg"
        )
    for e in res.excluded:
        click.echo(
            f"  station {e['id']}: excluded: {e['reason']} (angle mismatch {e['median_angle_mismatch_deg']:.2f} deg, pitch {e['median_pitch_mismatch_mm']:.1f} mm)"
        )
    for i, r in failures:
        click.echo(f"  station {i}: dropped: {r}")
    for w in res.warnings:
        click.echo(f"  WARNING: {w}")
    click.echo(f"wrote {out}")


@click.command(
    "handeye",
    epilog="""\b
Examples:
  calibkit synth handeye --setup eye-in-hand --out data/he
  calibkit synth handeye --setup eye-to-hand --out data/he2 --stations 30 --regime robot-noise --corrupt 2
""",
)
@click.option("--setup", type=click.Choice(["eye-in-hand", "eye-to-hand"]), required=True)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--stations", type=click.IntRange(3, 1000), default=15, show_default=True)
@click.option(
    "--regime",
    type=click.Choice(["camera-noise", "robot-noise", "none"]),
    default="camera-noise",
    show_default=True,
    help="camera-noise: precise arm, noisy board poses; robot-noise: the reverse.",
)
@click.option(
    "--corrupt",
    type=click.IntRange(0, 100),
    default=0,
    show_default=True,
    help="Stations whose robot pose is corrupted by 5° / 20 mm (a wrong joint log).",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.pass_obj
def synth_handeye(obj, setup, out_dir, stations, regime, corrupt, seed) -> None:
    """Write robot_poses.csv and target_poses.csv with a known X and Z (truth.yaml)."""
    from calibkit.geometry import make_transform, matrix_from_rotvec
    from calibkit.handeye import frame_names
    from calibkit.io import PoseTable, atomic_dir, provenance, write_poses_csv, write_yaml
    from calibkit.synthetic import HANDEYE_REGIMES, synth_handeye_stations

    rng = np.random.default_rng(seed)
    nz = HANDEYE_REGIMES.get(regime, {"robot": (0.0, 0.0), "camera": (0.0, 0.0)})
    st, truth = synth_handeye_stations(
        setup, stations, rng, robot_noise=nz["robot"], camera_noise=nz["camera"]
    )
    bad = (
        sorted(rng.choice(stations, size=min(corrupt, stations), replace=False).tolist())
        if corrupt
        else []
    )
    T_be = np.array([s.T_base_ee for s in st])
    for k in bad:
        axis = rng.normal(size=3)
        T_be[k] = T_be[k] @ make_transform(
            matrix_from_rotvec(np.radians(5) * axis / np.linalg.norm(axis)),
            0.02 * rng.normal(size=3) / np.sqrt(3),
        )
    ids = tuple(s.id for s in st)
    xn, zn = frame_names(setup)
    with atomic_dir(out_dir) as tmp:
        write_poses_csv(tmp / "robot_poses.csv", PoseTable(T=T_be, ids=ids, name="T_base_ee"))
        write_poses_csv(
            tmp / "target_poses.csv",
            PoseTable(T=np.array([s.T_cam_target for s in st]), ids=ids, name="T_cam_target"),
        )
        write_yaml(
            tmp / "truth.yaml",
            {
                "kind": "synth_handeye",
                **provenance(),
                "setup": setup,
                xn: truth["X"],
                zn: truth["Z"],
                "regime": regime,
                "robot_noise_deg_mm": list(nz["robot"]),
                "camera_noise_deg_mm": list(nz["camera"]),
                "corrupted_stations": [ids[k] for k in bad],
            },
        )
    click.echo(
        f"wrote {stations} stations to {out_dir} ({regime}; corrupted: {', '.join(ids[k] for k in bad) or 'none'})"
    )
