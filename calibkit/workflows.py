"""What each CLI command does, as one library call that returns a typed result.

The CLI parses its options, calls one function here and renders what comes back;
``import calibkit`` users get the same behaviour from the same call. Nothing here
prints or exits.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from calibkit.detect import DetectionResult, DetectOptions
from calibkit.errors import DegenerateError, InputError
from calibkit.fusion import FusionOptions
from calibkit.handeye import Station
from calibkit.intrinsics import CalibrationOptions
from calibkit.io import PoseTable
from calibkit.results import (
    DroppedStation,
    ErrorData,
    FusionResult,
    HandEyeResult,
    IntrinsicsResult,
    LocalizationResult,
    Record,
)
from calibkit.targets import TargetSpec

__all__ = [
    "Conversion",
    "EvaluationRun",
    "HandEyeRun",
    "IntrinsicsRun",
    "calibrate_from_images",
    "convert_file",
    "evaluate_from_files",
    "fuse_from_files",
    "handeye_from_inputs",
    "localize_from_files",
    "robot_poses_from_inputs",
]


#: ``progress(done, total)``: called as work advances (the CLI draws a bar).
Progress = Callable[[int, int], None]


def _counter(progress: Progress | None, total: int) -> Callable[[int], None] | None:
    """A ``step(n)`` callback counting up to ``total`` for a :data:`Progress`."""
    if progress is None:
        return None
    done = 0

    def step(n: int = 1) -> None:
        nonlocal done
        done += n
        progress(done, total)

    return step


# --------------------------------------------------------------------------- convert


@dataclass(frozen=True, eq=False)
class Conversion(Record):
    """One converted file: the family (``camera`` / ``poses``), formats, what was written."""

    src: str
    dst: str
    family: str
    fmt_in: str
    fmt_out: str
    count: int = 1
    description: str = ""

    @property
    def summary(self) -> str:
        return f"wrote {self.description} to {self.dst}"


def _pose_format(path: Path, given: str | None, *, output: bool = False) -> str | None:
    """The pose format of ``path`` (None: a camera file)."""
    from calibkit.pose_io import POSE_FORMATS, detect_pose_format

    if given in POSE_FORMATS:
        return given
    if given is not None:
        return None  # a camera format
    return detect_pose_format(path, output=output)


def convert_file(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    *,
    from_: str | None = None,
    to: str | None = None,
    euler_seq: str = "ZYX",
    degrees: bool = True,
    unit: str | None = None,
    camera_name: str | None = None,
    part: str | None = None,
    provenance: dict[str, Any] | None = None,
    rostopic: str | None = None,
    ids: str | os.PathLike[str] | None = None,
) -> Conversion:
    """Convert a camera file or a pose file between formats (``calibkit convert``).
    ``rostopic``: the image topic a Kalibr camchain names (default ``/cam0/image_raw``);
    ``ids``: a text file of one id per pose (e.g. the image stems), for pose files without ids.

    ``from_`` / ``to`` name formats of either family (default: detected from suffix and
    content); ``to`` may also be a pose-CSV form (``quat``, ``matrix``, ``euler``).
    ``provenance`` goes into camera files that have room for it (keys or a comment).
    """
    from calibkit.io import POSE_FORMS
    from calibkit.paths import check_output_file, input_file

    s, d = input_file(src), check_output_file(dst, inputs=[src])
    src_pose = _pose_format(s, from_)
    to_fmt = "csv" if to in POSE_FORMS else to
    from calibkit.pose_io import POSE_FORMATS

    pose_out = to_fmt in POSE_FORMATS or d.suffix.lower() == ".csv"
    dst_pose = _pose_format(d, to_fmt, output=True) if (src_pose or pose_out) else None
    if src_pose or dst_pose:
        from calibkit.pose_io import read_pose_file, write_pose_file

        if not src_pose:
            raise InputError(
                f"{s}: cannot tell the pose format; give --from ({', '.join(POSE_FORMATS)})"
            )
        if not dst_pose:
            raise InputError(
                f"{d}: cannot tell the pose format; give --to ({', '.join(POSE_FORMATS)})"
            )
        table = read_pose_file(s, src_pose, part=part, unit=unit)
        if ids is not None:
            table = _with_ids(table, ids)
        options = {}
        what = dst_pose
        if dst_pose == "csv":
            form = to if to in POSE_FORMS else "quat"
            options = {"form": form, "euler_seq": euler_seq, "degrees": degrees}
            what = f"csv, {form} form"
        write_pose_file(d, table, dst_pose, **options)
        return Conversion(
            str(s), str(d), "poses", src_pose, dst_pose, len(table),
            f"{len(table)} poses ({what}, metres)",
        )  # fmt: skip
    from calibkit.camera import detect_camera_format, load_camera_document, save_camera

    if to == "opencv-stereo":
        import numpy as np

        from calibkit.camera import load_stereo_pair, save_stereo_opencv

        left, right, T = load_stereo_pair(s, fmt=from_)
        save_stereo_opencv(d, left, right, T)
        return Conversion(
            str(s), str(d), "camera", from_ or detect_camera_format(s), "opencv-stereo", 2,
            f"stereo pair {left.width}x{left.height}, baseline {1000 * float(np.linalg.norm(T[:3, 3])):.1f} mm",
        )  # fmt: skip
    camera, _ = load_camera_document(s, fmt=from_, camera_name=camera_name)
    extra = dict(provenance or {})
    if rostopic is not None:
        extra["rostopic"] = rostopic
    written = save_camera(d, camera, fmt=to, extra=extra)
    return Conversion(
        str(s), str(d), "camera", from_ or detect_camera_format(s), written, 1,
        f"{camera.model} camera {camera.width}x{camera.height}",
    )  # fmt: skip


def _with_ids(table: PoseTable, path: str | os.PathLike[str]) -> PoseTable:
    """The table with the ids of a text file (one per line, blank lines and # comments
    skipped), which must hold one distinct id per pose."""
    from calibkit.paths import read_text

    names = [
        ln.split("#", 1)[0].strip() for ln in read_text(Path(path), what="ids file").splitlines()
    ]
    names = [n for n in names if n]
    if len(names) != len(table.T):
        raise InputError(f"{path}: {len(names)} ids for {len(table.T)} poses")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"{path}: repeated id(s) {', '.join(dup[:5])}")
    return PoseTable(table.T, tuple(names), table.name, source=table.source)


# --------------------------------------------------------------------------- intrinsics


@dataclass(frozen=True, eq=False)
class IntrinsicsRun(Record):
    """``calibkit intrinsics``: the target, what was detected in each image, the calibration."""

    target: TargetSpec
    images: tuple[str, ...]
    detection: DetectionResult
    result: IntrinsicsResult


def calibrate_from_images(
    target: str | os.PathLike[str] | TargetSpec,
    images: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    options: CalibrationOptions | None = None,
    detect_options: DetectOptions | None = None,
    camera_name: str = "camera",
    jobs: int | None = None,
    progress: Progress | None = None,
    say: Callable[[str], None] | None = None,
) -> IntrinsicsRun:
    """Detect the target in every image and calibrate (``calibkit intrinsics``).

    ``images`` is a folder, a glob pattern or a list of files. A board of another size
    than the spec's, a target found in no image, or too few usable views are errors
    that name the images and the commonest reason.
    """
    from calibkit.detect import detect_images, list_images
    from calibkit.intrinsics import calibrate
    from calibkit.targets import load_target

    spec, where = (
        (target, "target") if isinstance(target, TargetSpec) else (load_target(target), str(target))
    )
    files = (
        list_images(images) if isinstance(images, (str, os.PathLike)) else [Path(f) for f in images]
    )
    files = _distinct_images(files)
    det = detect_images(
        files, spec, options=detect_options, n_jobs=jobs, progress=_counter(progress, len(files))
    )
    _diagnose_detection(det, spec, where, len(files))
    size = det.image_size
    assert size is not None  # there are views
    try:
        res = calibrate(det.views, size, options=options, camera_name=camera_name, progress=say)
    except DegenerateError as exc:
        raise DegenerateError(f"{exc}{_failure_summary(det, len(files))}") from None
    return IntrinsicsRun(spec, tuple(str(f) for f in files), det, res)


def image_inputs(images: str | os.PathLike[str] | None) -> list[Path]:
    """What an ``--images`` option reads, for the output checks: the folder, or the files a
    glob pattern matches (none when it matches nothing: the reader says so)."""
    import glob

    if images is None:
        return []
    p = Path(images)
    if p.is_dir() or p.is_file():
        return [p]
    return [Path(f) for f in sorted(glob.glob(str(images)))]


def _distinct_images(files: Sequence[Path]) -> list[Path]:
    """``files`` without byte-identical copies: the same image copied N times is one view,
    not N (it would shrink the reported uncertainty by √N). Copies are dropped with a
    warning; an error when fewer than 3 distinct images remain."""
    import hashlib
    import warnings

    from calibkit.errors import CalibkitWarning
    from calibkit.paths import input_file

    first: dict[str, Path] = {}
    copies: list[tuple[Path, Path]] = []
    for f in files:
        input_file(f, "image file")  # a FIFO named img.png would block the read below
        try:
            with open(f, "rb") as fh:
                digest = hashlib.sha256(fh.read()).hexdigest()
        except OSError:
            continue  # unreadable: the detector reports it
        if digest in first:
            copies.append((f, first[digest]))
        else:
            first[digest] = f
    if not copies:
        return list(files)
    dup, orig = copies[0]
    if len(first) < 3:
        raise DegenerateError(
            f"{len(files)} images but only {len(first)} distinct: {dup.name} is an identical copy of "
            f"{orig.name}{f' (and {len(copies) - 1} more copies)' if len(copies) > 1 else ''}; "
            "calibration needs views of the board in different poses"
        )
    warnings.warn(
        f"{len(copies)} image(s) are identical copies of others (first: {dup.name} = {orig.name}); "
        "each is used once",
        CalibkitWarning,
        stacklevel=2,
    )
    dropped = {c for c, _ in copies}
    return [f for f in files if f not in dropped]


def _diagnose_detection(det: DetectionResult, spec: TargetSpec, where: str, n_images: int) -> None:
    """Errors for detections that cannot calibrate: the wrong board size in the spec, or
    the target in no image (with a hint when the spec's size is the likely cause)."""
    sizes = [f for f in det.failures if f.code in ("wrong_board_size", "lattice_mismatch")]
    if sizes and all(v.local_ids for v in det.views):
        f = min(sizes, key=lambda f: "the spec says" not in f.reason)  # one naming the size
        raise InputError(
            f"{where}: wrong board size: in image {f.name} {f.reason}; fix inner_corners (inner corners, not squares)"
        )
    if det.views:
        return
    reasons = "; ".join(f"{f.name}: {f.reason}" for f in det.failures[:3])
    hint = ""
    if spec.type == "checkerboard" and all(f.code == "not_found" for f in det.failures):
        hint = f" — check inner_corners {list(spec.inner_corners or ())} in {where} (inner corners, not squares)"
    raise DegenerateError(
        f"target not found in any of the {n_images} images ({reasons}{'; …' if len(det.failures) > 3 else ''}){hint}"
    )


def _failure_summary(det: DetectionResult, n_images: int) -> str:
    """`` (k of n images usable, m failed detection) — <commonest reason, an example>``."""
    why = ""
    top = det.commonest_failure()
    if top is not None:
        f, n = top
        why = (
            f" — {f.name}: {f.reason}" if n == 1 else f" — {n} of them, first {f.name}: {f.reason}"
        )
    return f" ({len(det.views)} of {n_images} images usable, {len(det.failures)} failed detection){why}"


# --------------------------------------------------------------------------- hand-eye


@dataclass(frozen=True, eq=False)
class HandEyeRun(Record):
    """``calibkit handeye``: the stations used, the ones dropped (no board pose) and the result."""

    result: HandEyeResult
    stations: tuple[Station, ...]
    dropped: tuple[DroppedStation, ...]
    inputs: tuple[str, ...]


def robot_poses_from_inputs(
    *,
    robot_poses: str | os.PathLike[str] | None = None,
    joints: str | os.PathLike[str] | None = None,
    robot: str | os.PathLike[str] | None = None,
) -> PoseTable:
    """``T_base_ee`` per station from a pose CSV, or from a joint log through a robot's
    forward kinematics (``joints`` with ``robot``: a shipped name or a table file)."""
    from calibkit.io import read_poses_csv

    if (robot_poses is None) == (joints is None):
        raise InputError("give exactly one of --robot-poses or --joints (with --robot)")
    if robot_poses is not None:
        if robot:
            raise InputError(
                "--robot goes with --joints (forward kinematics); --robot-poses are already poses"
            )
        return read_poses_csv(robot_poses, name="T_base_ee")
    from calibkit.kinematics import load_robot

    if not robot:
        raise InputError("--joints needs --robot (a shipped name or a table file)")
    r = load_robot(robot)
    log = r.read_joint_log(joints)  # type: ignore[arg-type]
    return PoseTable(T=r.fk_many(log.q), ids=log.ids, name="T_base_ee", source=str(joints))


@dataclass(frozen=True, eq=False)
class StationInputs(Record):
    """Stations built from files: matched robot and board poses, the robot poses without
    a board pose (and why), the corners and camera of image input, how they were paired."""

    stations: tuple[Station, ...]
    dropped: tuple[DroppedStation, ...]
    corners: Any
    camera: Any
    matched_by: str
    inputs: tuple[str, ...]


def stations_from_inputs(
    *,
    robot_poses: str | os.PathLike[str] | None = None,
    joints: str | os.PathLike[str] | None = None,
    robot: str | os.PathLike[str] | None = None,
    target_poses: str | os.PathLike[str] | None = None,
    images: str | os.PathLike[str] | None = None,
    camera: str | os.PathLike[str] | None = None,
    target: str | os.PathLike[str] | None = None,
    jobs: int | None = None,
    progress: Progress | None = None,
) -> StationInputs:
    """Hand-eye stations from files: robot poses (or joints + robot) and board poses (or
    images + camera + target spec), matched by id. Poses whose scale no robot cell has
    (millimetres in metre columns) are refused."""
    from calibkit.handeye import board_poses_from_images, check_pose_scale, match_stations
    from calibkit.io import read_poses_csv

    rt = robot_poses_from_inputs(robot_poses=robot_poses, joints=joints, robot=robot)
    rsrc = str(robot_poses if robot_poses is not None else joints)
    check_pose_scale(rt.T, "the robot poses (flange in the base frame)", rsrc)
    matched_by = "id"
    if (target_poses is None) == (images is None):
        raise InputError(
            "give exactly one of --target-poses or --images (with --camera and --target)"
        )
    failures: list[DroppedStation] = []
    corners = cam = None
    if target_poses is not None:
        tt = read_poses_csv(target_poses, name="T_cam_target")
        check_pose_scale(tt.T, "the board poses (board in the camera frame)", str(target_poses))
        if tt.ids is None:
            if rt.ids is not None:
                raise InputError(
                    f"{target_poses} has no id column but {rsrc} has: add ids to match stations"
                )
            if len(tt) != len(rt):
                raise InputError(
                    f"{target_poses} has {len(tt)} poses and {rsrc} {len(rt)}, and neither has an id "
                    "column: stations are paired by row order only when the counts match; add ids"
                )
            boards = {f"{i:04d}": T for i, T in enumerate(tt.T)}
            rt = PoseTable(T=rt.T, ids=tuple(sorted(boards)), name=rt.name, source=rt.source)
            matched_by = "order"
        else:
            boards = dict(zip(tt.ids, tt.T, strict=True))
        tsrc = str(target_poses)
    else:
        if camera is None or target is None or images is None:
            raise InputError("--images needs --camera and --target")
        from calibkit.detect import list_images

        files = list_images(images)
        boards, failures, cam, corners = board_poses_from_images(
            files, camera, target, jobs=jobs, progress=_counter(progress, len(files))
        )
        tsrc = str(images)
    match = match_stations(rt, boards, robot_source=rsrc, target_source=tsrc)
    seen = {f.id for f in failures}
    failures += [
        DroppedStation(i, "no board pose for this robot pose (board not detected or image missing)")
        for i in match.unmatched
        if i not in seen
    ]
    inputs = tuple(str(p) for p in (robot_poses, joints, target_poses, camera, target) if p)
    return StationInputs(tuple(match.stations), tuple(failures), corners, cam, matched_by, inputs)


def _with_dropped(exc: DegenerateError, st: StationInputs) -> DegenerateError:
    """``exc`` with the stations that had no board pose, and why."""
    why = "; ".join(f"{f.id}: {f.reason}" for f in st.dropped[:5])
    more = f"; … and {len(st.dropped) - 5} more" if len(st.dropped) > 5 else ""
    return DegenerateError(
        f"{exc} [{len(st.stations)} matched stations{'; dropped ' + why if why else ''}{more}]"
    )


def handeye_from_inputs(
    setup: str,
    *,
    robot_poses: str | os.PathLike[str] | None = None,
    joints: str | os.PathLike[str] | None = None,
    robot: str | os.PathLike[str] | None = None,
    target_poses: str | os.PathLike[str] | None = None,
    images: str | os.PathLike[str] | None = None,
    camera: str | os.PathLike[str] | None = None,
    target: str | os.PathLike[str] | None = None,
    method: str | None = None,
    reject_outliers: bool = True,
    jobs: int | None = None,
    progress: Progress | None = None,
    max_residual: tuple[float, float] | None = None,
) -> HandEyeRun:
    """Hand-eye calibration from files (``calibkit handeye``): the stations of
    :func:`stations_from_inputs`, solved; a solution whose residual exceeds
    ``max_residual`` (mm, deg; default :data:`calibkit.handeye.PLAUSIBLE_RESIDUAL`) is
    refused naming the convention mistake that fits."""
    from calibkit.handeye import PLAUSIBLE_RESIDUAL, calibrate_handeye

    st = stations_from_inputs(robot_poses=robot_poses, joints=joints, robot=robot, target_poses=target_poses,
                              images=images, camera=camera, target=target, jobs=jobs, progress=progress)  # fmt: skip
    try:
        res = calibrate_handeye(list(st.stations), setup=setup, method=method,
                                reject_outliers=reject_outliers, corners=st.corners, camera=st.camera,
                                max_residual=max_residual or PLAUSIBLE_RESIDUAL,
                                matched_by=st.matched_by)  # fmt: skip
    except DegenerateError as exc:
        raise _with_dropped(exc, st) from None
    except InputError as exc:
        if joints is None or robot is None or "no common mistake" not in str(exc):
            raise
        hint = joint_map_hint(setup, joints, robot, st.stations, max_residual or PLAUSIBLE_RESIDUAL)
        if hint is None:
            raise
        raise InputError(f"{exc.one_line().split('; no common mistake')[0]}: {hint}") from None
    if joints is not None and len(res.excluded) >= 2:
        hint = kinematic_error_hint(joints, [e.id for e in res.excluded])
        if hint:
            res = replace(res, warnings=(*res.warnings, hint))
    return HandEyeRun(res, st.stations, st.dropped, st.inputs)


def joint_map_hint(
    setup: str,
    joints: str | os.PathLike[str],
    robot: str | os.PathLike[str],
    stations: Sequence[Any],
    limits: tuple[float, float],
) -> str | None:
    """When hand-eye from a joint log fits badly, the usual ways a controller's joints
    differ from the table's, tried one at a time: a joint reversed, a joint coupled to the
    one before (FANUC's J3 = its J3 ± J2), a zero 90° off. The one that makes the stations
    fit (the smallest residual within ``limits``), as the table's ``controller`` block
    would state it; None when none fits."""
    import numpy as np

    from calibkit.handeye import Station, _quick_residual
    from calibkit.kinematics import load_robot

    r = load_robot(robot)
    log = r.read_joint_log(Path(joints))
    if log.ids is None:
        return None
    row = {i: k for k, i in enumerate(log.ids)}
    keep = [s for s in stations if s.id in row]
    if len(keep) < 4:
        return None
    Q = log.q[[row[s.id] for s in keep]]
    n = r.n_joints
    variants: list[tuple[str, str, np.ndarray]] = []
    for i in range(n):
        q = Q.copy()
        q[:, i] = -q[:, i]
        variants.append((f"J{i + 1} runs reversed", f"joint {i + 1}: {{sign: -1}}", q))
    for i in range(n - 1):
        if r.table.joints[i].type != r.table.joints[i + 1].type:
            continue
        for s in (1.0, -1.0):
            q = Q.copy()
            q[:, i + 1] += s * Q[:, i]
            sgn = "+" if s > 0 else "−"
            variants.append(
                (
                    f"J{i + 2} is reported coupled to J{i + 1} (table q{i + 2} = J{i + 2} {sgn} J{i + 1}, as FANUC controllers report J3)",
                    f"joint {i + 2}: {{coupling: {{J{i + 1}: {s:g}}}}}",
                    q,
                )
            )
    for i in range(n):
        if r.table.joints[i].type != "revolute":
            continue
        for s in (1.0, -1.0):
            q = Q.copy()
            q[:, i] += s * np.pi / 2
            variants.append(
                (
                    f"J{i + 1}'s zero is 90° off the table's",
                    f"joint {i + 1}: {{offset: {90 * s:g}}} (deg)",
                    q,
                )
            )
    import warnings

    fits = []
    for why, block, q in variants:
        try:
            with warnings.catch_warnings():  # a trial's joint values may pass a full turn
                warnings.simplefilter("ignore")
                T = r.fk_many(q, check_limits=False)
            alt = [Station(s.id, T[k], s.T_cam_target) for k, s in enumerate(keep)]
            mm, deg = _quick_residual(setup, alt)
        except (InputError, DegenerateError, np.linalg.LinAlgError, ValueError):
            continue
        if mm <= limits[0] and deg <= limits[1]:
            fits.append((mm / limits[0] + deg / limits[1], why, block, mm, deg))
    if not fits:
        return None
    _, why, block, mm, deg = min(fits)
    return (
        f"the joint log fits the table if {why} — read so, the stations fit to {mm:.2f} mm / "
        f"{deg:.3f} deg; state it in the table's controller block ({block})"
    )


def kinematic_error_hint(joints: str | os.PathLike[str], excluded: Sequence[str]) -> str | None:
    """When the stations are single-joint sweeps around a home configuration and the
    stations the consensus excluded are the far ends of sweeps, the residual pattern is
    that of a kinematic (DH table) error — a joint offset grows with the joint's
    excursion — not of bad stations: a warning that says so, else None.

    Sweeps: at least 60 % of the stations differ from the median configuration in at most
    one joint (by more than 0.01 rad / 10 mm). Ends: every excluded station moves one
    joint only, they belong to at most two joints' sweeps (or half as many as there are
    of them), and no station kept in those sweeps moves farther."""
    import numpy as np

    from calibkit.kinematics import read_joints_csv

    log = read_joints_csv(Path(joints))
    if log.ids is None:
        return None
    Q = np.asarray(log.q, float).reshape(len(log.ids), -1)
    dev, moved, sweeps = _sweep_pattern(Q)
    if not sweeps:
        return None  # not sweeps: no pattern to read
    where = {i: k for k, i in enumerate(log.ids)}
    ks = [where[i] for i in excluded if i in where]
    if len(ks) < 2:
        return None
    by_joint: dict[int, list[int]] = {}
    for k in ks:
        if moved[k].sum() != 1:
            return None
        by_joint.setdefault(int(np.argmax(moved[k])), []).append(k)
    if len(by_joint) > max(2, len(ks) // 2):
        return None  # spread over the arm's joints: no cluster
    for j, members in by_joint.items():
        sweep = np.flatnonzero(moved[:, j] & (moved.sum(axis=1) == 1))
        kept = [k for k in sweep if k not in set(members)]
        if kept and dev[members, j].min() < dev[kept, j].max():
            return None  # not the sweep's far end
    named = {j + 1 for j in by_joint}
    return (
        f"the {len(ks)} excluded stations are the far ends of the sweeps of "
        f"{', '.join(f'J{j}' for j in sorted(named))}: that residual pattern looks like a "
        "kinematic (DH table) error rather than bad stations; check the arm with `calibkit "
        "robot calibrate` before trusting this result"
    )


#: Fewest poses a time-stamped stream may hold.
MIN_STREAM_POSES = 3


def _timed_poses(
    path: str | os.PathLike[str], what: str, fmt: str | None = None
) -> tuple[Any, Any]:
    """Times (s) and poses of a pose stream: a TUM file (timestamp first; ``.txt`` or
    ``.tum``) or a pose CSV whose ``id`` column holds the time in seconds (``fmt`` names
    the format). Times are numbers, compared as numbers: finite, sorted; a repeated time
    keeps its first pose (a warning says how many were dropped)."""

    import numpy as np

    from calibkit.paths import input_file
    from calibkit.pose_io import read_pose_file, read_tum_stream, time_ordered

    p = Path(path)
    if fmt is None and p.suffix.lower() in (".txt", ".tum"):
        fmt = "tum"
    table = read_tum_stream(input_file(p, "TUM file")) if fmt == "tum" else read_pose_file(p, fmt)
    try:
        t = np.array([float(i) for i in (table.ids or ())])
    except ValueError:
        raise InputError(
            f"{p}: {what}: the ids must be times in seconds (a TUM file, or a pose CSV whose id is t_s)"
        ) from None
    if len(t) != len(table.T):
        raise InputError(f"{p}: {what}: no timestamps (a TUM file, or a pose CSV whose id is t_s)")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        shown = (table.ids or ())[bad[0]]
        raise InputError(
            f"{p}: {what}: pose {bad[0] + 1} has time {shown!r}; times must be finite seconds"
        )
    t, T = time_ordered(t, np.asarray(table.T), f"{p}: {what}")
    if len(t) < MIN_STREAM_POSES:
        raise InputError(
            f"{p}: {what}: {len(t)} distinct time stamp(s); a stream needs at least {MIN_STREAM_POSES}"
        )
    return t, T


def handeye_from_streams(
    setup: str,
    robot_stream: str | os.PathLike[str],
    target_stream: str | os.PathLike[str],
    *,
    offset_s: float | None = None,
    mode: str = "still",
    method: str | None = None,
    max_residual: tuple[float, float] | None = None,
    robot_format: str | None = None,
    target_format: str | None = None,
) -> tuple[HandEyeRun, Any]:
    """``calibkit handeye stream``: stations from a robot pose stream and a board pose
    stream (:func:`calibkit.posestream.stations_from_streams`: clock offset, still
    segments), solved."""
    from calibkit.handeye import PLAUSIBLE_RESIDUAL, calibrate_handeye
    from calibkit.posestream import stations_from_streams

    tr, Tr = _timed_poses(robot_stream, "robot stream", robot_format)
    tc, Tc = _timed_poses(target_stream, "board stream", target_format)
    ss = stations_from_streams(tr, Tr, tc, Tc, offset_s=offset_s, mode=mode)
    res = calibrate_handeye(list(ss.stations), setup=setup, method=method,
                            max_residual=max_residual or PLAUSIBLE_RESIDUAL)  # fmt: skip
    res, ss = _stream_sigma(setup, tr, Tr, tc, Tc, ss, res)
    return HandEyeRun(res, ss.stations, (), (str(robot_stream), str(target_stream))), ss


def _stream_sigma(
    setup: str, tr: Any, Tr: Any, tc: Any, Tc: Any, ss: Any, res: Any
) -> tuple[Any, Any]:
    """The result with 1σ that survive a stream's errors correlated in time and its clock:
    each validated σ becomes sqrt(max(validated, drift bootstrap)² + (offset effect)²)
    (:func:`calibkit.posestream.stream_uncertainty`)."""
    import numpy as np

    from calibkit.handeye import OPENCV_METHODS
    from calibkit.posestream import stream_uncertainty

    used = set(res.station_ids)  # the stations the solve kept, with their time spans
    pairs = [(s, sp) for s, sp in zip(ss.stations, ss.spans_s, strict=True) if s.id in used]
    kept = replace(ss, stations=tuple(s for s, _ in pairs), spans_s=tuple(sp for _, sp in pairs))
    method = res.method if res.method in ("azb", "lsq", "tsai", *OPENCV_METHODS) else "azb"
    unc = stream_uncertainty(setup, tr, Tr, tc, Tc, kept, res.camera_pose.T, method=method)

    def combine(valid: Any, stated: Any, drift: Any, off: Any) -> tuple[float, ...] | None:
        base = valid if valid is not None else stated
        if base is None:
            return None
        v = np.sqrt(np.maximum(np.asarray(base), np.asarray(drift)) ** 2 + np.asarray(off) ** 2)
        return tuple(float(x) for x in v)

    t = combine(
        res.std_validated_translation_mm,
        res.std_translation_mm,
        unc.drift_translation_mm,
        unc.offset_translation_mm,
    )
    r = combine(
        res.std_validated_rotation_deg,
        res.std_rotation_deg,
        unc.drift_rotation_deg,
        unc.offset_rotation_deg,
    )
    res = replace(res, std_validated_translation_mm=t, std_validated_rotation_deg=r)
    return res, replace(ss, uncertainty=unc)


@dataclass(frozen=True, eq=False)
class HandEyeCheckRun(Record):
    """``calibkit handeye verify``: the check, the stations that had no board pose."""

    check: Any
    dropped: tuple[DroppedStation, ...]
    inputs: tuple[str, ...]


def verify_handeye_from_inputs(
    result: str | os.PathLike[str],
    *,
    robot_poses: str | os.PathLike[str] | None = None,
    joints: str | os.PathLike[str] | None = None,
    robot: str | os.PathLike[str] | None = None,
    target_poses: str | os.PathLike[str] | None = None,
    images: str | os.PathLike[str] | None = None,
    camera: str | os.PathLike[str] | None = None,
    target: str | os.PathLike[str] | None = None,
    board_moved: bool = False,
    max_rms_mm: float | None = None,
    max_rms_deg: float | None = None,
    jobs: int | None = None,
    progress: Progress | None = None,
) -> HandEyeCheckRun:
    """Check a hand-eye result on new stations (see :func:`calibkit.handeye.verify_handeye`).

    The board is compared with the result's fixed board pose unless ``board_moved`` (or the
    result has none): then with the other new stations. With a target spec (image input,
    or ``target`` given) positions are measured at the board's centre."""
    from calibkit.handeye import frame_names, handeye_document, read_handeye_file, verify_handeye
    from calibkit.targets import load_target

    setup, X, _ = read_handeye_file(result, kinds=("handeye", "handeye_truth"))
    Z = None
    if not board_moved and frame_names(setup)[1] in handeye_document(result):
        Z = read_handeye_file(result, kinds=("handeye", "handeye_truth"), fixed=True)[1]
    st = stations_from_inputs(robot_poses=robot_poses, joints=joints, robot=robot, target_poses=target_poses,
                              images=images, camera=camera, target=target, jobs=jobs, progress=progress)  # fmt: skip
    point = load_target(target).centre() if target is not None else None
    try:
        check = verify_handeye(setup, X, list(st.stations), Z=Z, point=point,
                               max_rms_mm=max_rms_mm, max_rms_deg=max_rms_deg)  # fmt: skip
    except DegenerateError as exc:
        raise _with_dropped(exc, st) from None
    return HandEyeCheckRun(check, st.dropped, (str(result), *st.inputs))


def parse_range(spec: str | None, option: str, *, lo: float = 0.0) -> tuple[float, float] | None:
    """``"MIN,MAX"`` as two finite numbers ``lo <= MIN < MAX``; None when not given."""
    import math

    if spec is None:
        return None
    try:
        a, b = (float(v) for v in spec.split(","))
    except ValueError:
        raise InputError(f"{option}: expected MIN,MAX (two numbers), got {spec!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a < b):
        raise InputError(f"{option} {spec}: need {lo:g} <= MIN < MAX, finite")
    return a, b


def synth_handeye_poses(
    out_dir: str | os.PathLike[str],
    setup: str,
    n_stations: int,
    rng: Any,
    *,
    regime: str = "camera-noise",
    corrupt: int = 0,
    n_verify: int = 0,
    mount: str | os.PathLike[str] | None = None,
    stream_offset_s: float | None = None,
    force: bool = False,
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """``calibkit synth handeye`` (pose level): stations with a known X and Z, the camera
    mount X from a hand-eye file ``mount`` when given (a paper's rig); with
    ``stream_offset_s`` (``--stream``) the time-stamped streams of a session over
    ``n_stations`` stops instead, the robot clock ahead by that offset."""
    from calibkit.paths import atomic_dir
    from calibkit.synthetic import make_handeye_dataset

    if stream_offset_s is not None:
        from calibkit.synthetic.handeye import make_handeye_stream_dataset

        if mount is not None or corrupt or n_verify or regime != "camera-noise":
            raise InputError(
                "--stream writes a clean session (no --mount, --corrupt, --verify-stations, --regime)"
            )
        if abs(stream_offset_s) > 0.5:
            raise InputError(
                f"--offset-s {stream_offset_s:g}: keep the clock offset within ±0.5 s (what handeye stream searches)"
            )
        with atomic_dir(out_dir, force=force) as tmp:
            return make_handeye_stream_dataset(
                tmp, setup, rng, n_poses=n_stations, offset_s=stream_offset_s, provenance=provenance
            )

    X = None
    if mount is not None:
        from calibkit.handeye import read_handeye_file

        _, X, _ = read_handeye_file(
            mount, kinds=("handeye", "handeye_truth", "synth_handeye"), setup=setup
        )
    with atomic_dir(out_dir, force=force, inputs=[mount]) as tmp:
        return make_handeye_dataset(
            tmp, setup, n_stations, rng, regime=regime, corrupt=corrupt, n_verify=n_verify,
            X=X, provenance=provenance,
        )  # fmt: skip


def synth_handeye_images(
    out_dir: str | os.PathLike[str],
    setup: str,
    n_stations: int,
    rng: Any,
    *,
    camera: str | os.PathLike[str] | None = None,
    target: str | os.PathLike[str] | None = None,
    robot: str | None = None,
    distance_m: str | tuple[float, float] | None = None,
    regime: str = "camera-noise",
    corrupt: int = 0,
    n_verify: int = 0,
    force: bool = False,
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """``calibkit synth handeye --images``: station images rendered through ``camera``
    (a file, or the default 1280x720 camera) of ``target`` (a spec file, or a ChArUco
    7x5), placed within ``robot``'s reach with joint logs when a robot is named."""
    from calibkit.camera import load_camera
    from calibkit.kinematics import load_robot
    from calibkit.paths import atomic_dir
    from calibkit.synthetic.handeye import DEFAULT_HANDEYE_TARGET, make_handeye_image_dataset
    from calibkit.synthetic.intrinsics import INTRINSICS_PRESETS
    from calibkit.targets import load_target

    cam = load_camera(camera) if camera is not None else INTRINSICS_PRESETS["clean"].camera
    spec = load_target(target) if target is not None else DEFAULT_HANDEYE_TARGET
    arm = load_robot(robot) if robot else None
    dist = (
        parse_range(distance_m, "--distance-m", lo=0.05)
        if isinstance(distance_m, str)
        else distance_m
    )
    with atomic_dir(out_dir, force=force, inputs=[camera, target]) as tmp:
        return make_handeye_image_dataset(
            tmp, setup, n_stations, rng, camera=cam, spec=spec, robot=arm, regime=regime,
            corrupt=corrupt, distance_m=dist, n_verify=n_verify, provenance=provenance,
        )  # fmt: skip


def synth_scene_dataset(
    out_dir: str | os.PathLike[str],
    rng: Any,
    *,
    frames: int = 12,
    occlusion: str = "mixed",
    objects: int = 4,
    setup: str | None = None,
    both_setups: bool = False,
    camera: str | os.PathLike[str] | None = None,
    shape: str = "sphere",
    object_size_mm: float | None = None,
    depth_holes: str = "light",
    mount: str | os.PathLike[str] | None = None,
    distance_m: str | None = None,
    leaves: str = "disc",
    touching: float = 0.0,
    trials: int = 1,
    vibration: str | None = None,
    duration_s: float = 10.0,
    fps: float = 30.0,
    imu_hz: float = 200.0,
    imu_clock_offset_s: float = 0.0,
    points_only: bool = False,
    no_attitude: bool = False,
    force: bool = False,
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """``calibkit synth scene``: an RGB-D scene dataset (``setup`` eye-in-hand: robot poses
    and the true mount; eye-to-hand: a fixed camera) or, with ``vibration``, a stream."""
    from calibkit.camera import load_camera
    from calibkit.paths import atomic_dir
    from calibkit.synthetic import (
        SCENE_CAMERA,
        SCENE_T_EE_CAM,
        make_scene_dataset,
        make_vibration_dataset,
    )
    from calibkit.synthetic.scenes import scene_camera_pose

    if both_setups:
        raise InputError("--eye-in-hand and --eye-to-hand: a scene has one camera setup")
    cam = load_camera(camera) if camera is not None else SCENE_CAMERA
    if vibration is not None:
        scene_only = [n for n, v in (("--eye-to-hand", setup == "eye-to-hand"), ("--shape", shape != "sphere"), ("--depth-holes", depth_holes != "light"), ("--trials", trials != 1), ("--mount", mount is not None), ("--distance-m", distance_m), ("--leaves", leaves != "disc")) if v]  # fmt: skip
        if scene_only:
            raise InputError(f"{', '.join(scene_only)} apply to scenes, not --vibration streams")
        if object_size_mm is not None and points_only:
            raise InputError(
                "--object-size-mm sizes rendered fruit; a --points-only stream has none "
                "(give the size to fuse --object-size-mm)"
            )
        with atomic_dir(out_dir, force=force, inputs=[camera]) as tmp:
            return make_vibration_dataset(
                tmp, vibration, rng, duration_s=duration_s, fps=fps, imu_hz=imu_hz, n_targets=objects,
                occlusion="slight" if occlusion == "mixed" else occlusion, render=not points_only,
                camera=cam if camera is not None else None, attitude=not no_attitude,
                imu_clock_offset_s=imu_clock_offset_s, provenance=provenance,
                object_size_m=None if object_size_mm is None else object_size_mm / 1000,
            )  # fmt: skip
    if points_only or no_attitude:
        raise InputError("--points-only and --no-attitude apply to --vibration streams")
    dist = parse_range(distance_m, "--distance-m", lo=0.1)
    if dist is not None and dist[1] > 1.5:
        raise InputError(
            f"--distance-m {distance_m}: objects stand in front of a background at 1.6 m; use MAX <= 1.5"
        )
    T_mount = None
    if mount is not None:
        from calibkit.handeye import read_handeye_file

        if setup is None:
            raise InputError(
                "--mount gives the camera mount of --eye-in-hand or --eye-to-hand; give one"
            )
        _, T_mount, _ = read_handeye_file(
            mount, kinds=("handeye", "handeye_truth", "synth_handeye"), setup=setup
        )
    with atomic_dir(out_dir, force=force, inputs=[camera, mount]) as tmp:
        return make_scene_dataset(
            tmp, cam, rng, n_frames=frames, occlusion=occlusion, n_objects=objects,
            T_ee_cam=(SCENE_T_EE_CAM if T_mount is None else T_mount) if setup == "eye-in-hand" else None,
            T_base_cam=(scene_camera_pose(rng) if T_mount is None else T_mount) if setup == "eye-to-hand" else None,
            shape=shape, object_size_m=None if object_size_mm is None else object_size_mm / 1000,
            depth_holes=depth_holes, n_trials=trials, distance_m=dist, leaves=leaves,
            touching=touching, provenance=provenance,
        )  # fmt: skip


# --------------------------------------------------------------------------- localisation


def localize_from_files(
    camera: str | os.PathLike[str],
    depth: str | os.PathLike[str],
    *,
    boxes: str | os.PathLike[str] | None = None,
    rgb: str | os.PathLike[str] | None = None,
    method: str = "sphere",
    depth_scale_m_per_unit: float = 0.001,
    radius_m: float = 0.0375,
    min_valid_ratio: float = 0.3,
    handeye: str | os.PathLike[str] | None = None,
    robot_poses: str | os.PathLike[str] | None = None,
    tool_offset: str | None = None,
    box_filter: Any = None,
    estimator: Mapping[str, Any] | None = None,
) -> LocalizationResult:
    """Locate every detected box in 3D (``calibkit localize``): boxes from YOLO labels or
    a CSV (``boxes``), or the colour detector on colour images (``rgb``); camera frame,
    and the base (and tool) frame through the hand-eye result and robot poses.
    ``box_filter`` (:class:`calibkit.localize.BoxFilter`) drops boxes as the papers do;
    ``estimator`` holds the estimator's options (``sigma_frac``, ``kappa_m``,
    ``depth_reference``, ``shrink``)."""
    from calibkit.camera import load_camera
    from calibkit.detectors import detect_boxes, read_boxes
    from calibkit.frames import FrameChain
    from calibkit.localize import depth_files, locate_frames

    cam = load_camera(camera)
    depths = depth_files(Path(depth))
    if (boxes is None) == (rgb is None):
        raise InputError(
            "give exactly one of --boxes (detections from a file) or --rgb (run the colour detector)"
        )
    chain = FrameChain.from_files(handeye=handeye, robot_poses=robot_poses, tool_offset=tool_offset)
    found = (
        detect_boxes(rgb, image_size=cam.size) if rgb is not None else read_boxes(boxes, cam.size)  # type: ignore[arg-type]
    )
    unknown = sorted(set(found) - set(depths))
    if unknown:
        raise InputError(
            f"{boxes or rgb}: boxes for frame(s) without a depth image: {', '.join(unknown[:5])}"
        )
    return locate_frames(cam, depths, found, method, chain=chain, depth_scale_m_per_unit=depth_scale_m_per_unit,
                         radius_m=radius_m, min_valid_ratio=min_valid_ratio, box_filter=box_filter,
                         **dict(estimator or {}))  # fmt: skip


# --------------------------------------------------------------------------- evaluation


@dataclass(frozen=True, eq=False)
class EvaluationRun(Record):
    """``calibkit evaluate``: the error table of a harness run and how to report it
    (scene datasets by method and occlusion; streams by method and fusion stage, with the
    verdict on the final stage)."""

    data: ErrorData
    stream: bool
    sweep: Any = None  # ParameterSweep with --sweep

    @property
    def by(self) -> list[str]:
        return ["method", "stage"] if self.stream else ["method", "occlusion"]

    @property
    def verdict_by(self) -> list[str]:
        return ["method", "stage"] if self.stream else ["method"]

    @property
    def verdict_where(self) -> dict[str, str] | None:
        return {"stage": "kalman"} if self.stream else None

    @property
    def target_col(self) -> str | None:
        """``target`` when the dataset repeats its scenes (``synth scene --trials``): the
        report then adds accuracy vs repeatability and mean |e| ± SE over targets."""
        df = self.data.df
        if self.stream or "trial" not in df.columns or "target" not in df.columns:
            return None
        return "target" if df["trial"].nunique() > 1 else None


def evaluate_from_files(
    dataset: str | os.PathLike[str],
    methods: Sequence[str],
    *,
    camera: str | os.PathLike[str] | None = None,
    handeye: str | os.PathLike[str] | None = None,
    detector: str = "labels",
    truth: str = "centre",
    radius_m: float = 0.0375,
    box_filter: Any = None,
    estimator: Mapping[str, Any] | None = None,
    sweep: str | None = None,
    progress: Progress | None = None,
) -> EvaluationRun:
    """Run detector + localisation (+ the frame chain, + fusion on streams) on a dataset
    with ground truth (``calibkit evaluate``); see :func:`calibkit.evaluate.evaluate_dataset`
    and :func:`calibkit.evaluate.evaluate_stream`. ``sweep`` (``name=start:stop:step,…``)
    also runs the one method over a grid of its options
    (:func:`calibkit.evaluate.sweep_dataset`)."""
    from calibkit.camera import load_camera
    from calibkit.datasets import is_stream
    from calibkit.evaluate import TRUTH_ALIASES, evaluate_dataset, evaluate_stream, sweep_dataset
    from calibkit.handeye import read_handeye_file

    if not methods:
        raise InputError("--method: give at least one estimator")
    cam = load_camera(camera) if camera is not None else None
    T_ee_cam = T_base_cam = None
    if handeye is not None:
        setup, T, _ = read_handeye_file(handeye, kinds=("handeye", "handeye_truth"))
        T_ee_cam, T_base_cam = (T, None) if setup == "eye-in-hand" else (None, T)
    grid = parse_sweep(sweep) if sweep is not None else None
    if grid is not None and len(methods) != 1:
        raise InputError(
            f"--sweep tunes one estimator: give one --method (got {', '.join(methods)})"
        )
    if is_stream(dataset):
        if grid is not None:
            raise InputError(f"{dataset}: --sweep runs on scene datasets, not streams")
        if T_base_cam is not None:
            raise InputError(
                f"{handeye}: a stream dataset is seen from an eye-in-hand camera; this result is eye-to-hand"
            )
        if TRUTH_ALIASES.get(truth, truth) != "centre":
            raise InputError(
                f"{dataset}: a stream dataset has the targets' centres as truth only (--truth centre), not {truth!r}"
            )
        data = evaluate_stream(dataset, methods, camera=cam, T_ee_cam=T_ee_cam, detector=detector,
                               radius_m=radius_m, progress=progress)  # fmt: skip
        return EvaluationRun(data, True)
    common = dict(camera=cam, T_ee_cam=T_ee_cam, T_base_cam=T_base_cam, detector=detector, truth=truth,
                  radius_m=radius_m, box_filter=box_filter, estimator=estimator)  # fmt: skip
    data = evaluate_dataset(dataset, methods, progress=progress, **common)
    swept = sweep_dataset(dataset, methods[0], grid, **common) if grid is not None else None
    return EvaluationRun(data, False, swept)


#: The values each sweepable option may take: (lowest, highest, lowest included?).
SWEEP_RANGES = {
    "sigma_frac": (0.0, 10.0, False),
    "kappa_mm": (0.0, 1e4, False),
    "roi_shrink": (0.0, 1.0, False),
    "radius_mm": (0.0, 1e4, False),
    "min_valid_ratio": (0.0, 1.0, False),
}


def parse_sweep(spec: str) -> dict[str, list[float]]:
    """``sigma_frac=0.05:0.8:0.05,kappa_mm=5:50:5`` (start:stop:step, stop included, or
    one value) as ``{name: values}``; ``sigma`` and ``kappa`` are accepted for the first two."""
    import math

    aliases = {
        "sigma": "sigma_frac",
        "kappa": "kappa_mm",
        "shrink": "roi_shrink",
        "radius": "radius_mm",
    }
    out: dict[str, list[float]] = {}
    for part in (p.strip() for p in spec.split(",") if p.strip()):
        name, eq, rng = part.partition("=")
        name = aliases.get(name.strip(), name.strip())
        try:
            nums = [float(v) for v in rng.split(":")]
        except ValueError:
            nums = []
        if not eq or len(nums) not in (1, 3) or not all(math.isfinite(v) for v in nums):
            raise InputError(
                f"--sweep: expected name=start:stop:step (or name=value), got {part!r}"
            )
        if name in out:
            raise InputError(f"--sweep names {name} twice")
        if len(nums) == 1:
            values = nums
        else:
            a, b, step = nums
            if step <= 0 or b < a:
                raise InputError(f"--sweep {part}: need start <= stop and step > 0")
            count = (b - a) / step
            if not math.isfinite(count) or count > 1000:
                raise InputError(
                    f"--sweep {part}: more than 1001 values; at most 1001 per parameter"
                )
            k = math.floor(count + 1e-9)
            values = [round(a + i * step, 12) for i in range(k + 1)]
        if name in SWEEP_RANGES:
            lo, hi, closed = SWEEP_RANGES[name]
            off = [v for v in values if not ((v >= lo if closed else v > lo) and v <= hi)]
            if off:
                raise InputError(
                    f"--sweep {part}: {name} = {off[0]:g} is outside its range "
                    f"{'[' if closed else '('}{lo:g}, {hi:g}]"
                )
        out[name] = values
    if not out:
        raise InputError("--sweep: give at least one name=start:stop:step")
    return out


# --------------------------------------------------------------------------- fusion


def fuse_from_files(
    points: str | os.PathLike[str],
    *,
    frames: str | os.PathLike[str] | None = None,
    imu: str | os.PathLike[str] | None = None,
    T_imu_cam: str | os.PathLike[str] | None = None,
    T_ee_imu: str | os.PathLike[str] | None = None,
    handeye: str | os.PathLike[str] | None = None,
    robot_poses: str | os.PathLike[str] | None = None,
    imu_time_offset_s: float | str = 0.0,
    options: FusionOptions | None = None,
    truth: str | os.PathLike[str] | None = None,
    object_size_mm: float | None = None,
    motion_bins: Sequence[float] | None = None,
    motion_labels: Sequence[str] | None = None,
) -> FusionResult:
    """Fuse localised points with an IMU (``calibkit fuse``): read the points (and frame
    times), carry them through the frame chain (hand-eye + nominal robot poses), align the
    IMU (``imu_time_offset_s`` seconds, or ``"auto"`` to estimate it from the points),
    fuse, and score every stage against ``truth`` when given — overall and per
    motion-intensity bin (``motion_bins`` thresholds on δ, default 0.8, 2.0, named
    ``motion_labels``), relative to ``object_size_mm`` when given."""
    import dataclasses as dc

    from calibkit.datasets import read_imu_csv, read_points_csv
    from calibkit.evaluate import MOTION_BINS, motion_bin_labels, stage_error_tables
    from calibkit.frames import FrameChain
    from calibkit.fusion import FusionOptions, estimate_time_offset, fuse_points
    from calibkit.pose_io import read_transform_file

    if truth is not None and handeye is None:
        raise InputError(
            "--truth compares base-frame positions: give --handeye and --robot-poses too"
        )
    bins = tuple(motion_bins) if motion_bins is not None else MOTION_BINS
    labels = motion_bin_labels(bins, motion_labels)
    if truth is None and (
        object_size_mm is not None or motion_bins is not None or motion_labels is not None
    ):
        raise InputError(
            "--object-size-mm, --motion-bins and --motion-labels grade errors against --truth: give --truth too"
        )
    pts = read_points_csv(points, frames=frames)
    chain = FrameChain.from_files(handeye=handeye, robot_poses=robot_poses,
                                  kinds=("handeye", "handeye_truth"), setup="eye-in-hand")  # fmt: skip
    Tn = chain.T_base_cam_many(pts.frame)
    T_ic = None
    if T_imu_cam is not None:
        T_ic = read_transform_file(T_imu_cam, "T_imu_cam", max_translation_m=1.0)
    elif T_ee_imu is not None:
        if chain.T_ee_cam is None:
            raise InputError("--T-ee-imu needs --handeye (T_imu_cam = T_ee_imu⁻¹ · T_ee_cam)")
        from calibkit.geometry import invert_transform

        T_ic = (
            invert_transform(read_transform_file(T_ee_imu, "T_ee_imu", max_translation_m=1.0))
            @ chain.T_ee_cam
        )
    stream = read_imu_csv(imu) if imu is not None else None
    opts = options or FusionOptions()
    offset, scatter = _imu_offset(imu_time_offset_s, pts, Tn, stream, T_ic, estimate_time_offset)
    opts = dc.replace(opts, time_offset_s=offset)
    df = fuse_points(pts.frame, pts.t_s, pts.p_cam, Tn, imu=stream, T_imu_cam=T_ic, params=opts)
    if pts.box is not None:
        df.insert(2, "box", list(pts.box))
    stages = by_motion = None
    if truth is not None:
        stages, by_motion = stage_error_tables(
            df, truth, frame=chain.frame_name, window=opts.window, thresholds=bins, labels=labels,
            object_size_mm=object_size_mm,
        )  # fmt: skip
    return FusionResult(
        chain.frame_name, df, dc.asdict(opts), offset, scatter is not None, scatter, stages,
        by_motion, object_size_mm, df.attrs.get("model"),
    )  # fmt: skip


def _imu_offset(
    spec: float | str, pts: Any, Tn: Any, stream: Any, T_ic: Any, estimate: Callable[..., Any]
) -> tuple[float, float | None]:
    """The IMU clock offset (s): given, or ``auto`` (estimated from the points' jitter,
    with the scatter it reached)."""
    if spec == "auto":
        if stream is None or T_ic is None:
            raise InputError("--imu-time-offset-s auto needs --imu and --T-imu-cam")
        off, sc = estimate(pts.t_s, pts.p_cam, Tn, stream, T_ic)
        return float(off), float(sc)
    try:
        return float(spec), None
    except ValueError:
        raise InputError(f"--imu-time-offset-s: expected seconds or 'auto', got {spec!r}") from None


# --------------------------------------------------------------------------- kinematic calibration


@dataclass(frozen=True, eq=False)
class KinematicRun:
    """``calibkit robot calibrate``: the robot, the stations used (ids), the hand-eye
    pair (X, Z) with the nominal table, the kinematic calibration and the held-out
    board-position RMS (mm) with the nominal and the calibrated table (None without folds)."""

    robot: Any
    ids: tuple[str, ...]
    handeye: Any
    result: Any
    heldout_mm: tuple[float, float] | None
    #: a second session's board-position RMS (mm), nominal and calibrated table, and its
    #: station count (None without --test-joints)
    test_session_mm: tuple[float, float, int] | None = None
    #: held-out RMS (mm) with each fold a region of joint space (kincal.cluster_folds)
    heldout_cluster_mm: tuple[float, float] | None = None


def calibrate_kinematics_from_files(
    robot: str | os.PathLike[str],
    joints: str | os.PathLike[str],
    target_poses: str | os.PathLike[str] | None = None,
    *,
    setup: str | None,
    images: Any = None,
    camera: Any = None,
    target: Any = None,
    positions: str | os.PathLike[str] | None = None,
    unit: str | None = None,
    params: Sequence[str] | None = None,
    folds: int = 5,
    test_joints: str | os.PathLike[str] | None = None,
    test_target_poses: str | os.PathLike[str] | None = None,
    test_positions: str | os.PathLike[str] | None = None,
) -> KinematicRun:
    """Joint log + board poses (a pose CSV, or detected in ``images`` with ``camera`` and
    ``target``; matched by id = image stem) → hand-eye with the nominal table, then the
    table's row errors with X and Z (:func:`calibkit.kincal.calibrate_kinematics`) and the
    k-fold held-out comparisons (by station and by region of joint space). With
    ``positions`` (a tracker's point per station, :func:`calibkit.io.read_positions_csv`)
    the setup is ``tracker``: the tool point and the tracker's pose replace X and Z."""
    import numpy as np

    from calibkit.io import read_poses_csv, read_positions_csv
    from calibkit.kincal import DELTA_NAMES, calibrate_kinematics, heldout_errors, nominal_handeye
    from calibkit.kinematics import load_robot

    setup = _kinematic_setup(
        setup, target_poses, images, positions, test_target_poses, test_positions
    )
    test_meas = test_positions if setup == "tracker" else test_target_poses
    r = load_robot(robot)
    log = r.read_joint_log(Path(joints))

    def measured(path: Any) -> tuple[tuple[str, ...], Any]:
        if setup == "tracker":
            pt = read_positions_csv(path, unit=unit)
            return pt.ids, pt.P
        tp = read_poses_csv(path, name="T_cam_target")
        if tp.ids is None:
            raise InputError(
                f"{path}: kinematic calibration pairs joints and board poses by id: give an id column"
            )
        return tp.ids, np.asarray(tp.T)

    if (test_joints is None) != (test_meas is None):
        second = "--test-positions" if setup == "tracker" else "--test-target-poses"
        raise InputError(f"a test session needs both --test-joints and {second}")
    test_set = None
    if test_joints is not None and test_meas is not None:  # read before the work
        tlog = r.read_joint_log(Path(test_joints))
        test_set = _paired_by_id(
            tlog, *measured(test_meas), "the test session", 3, str(test_joints)
        )[:2]
    if images is not None:
        from calibkit.handeye import board_poses_from_images

        if camera is None or target is None:
            raise InputError("--images needs --camera and --target")
        bp = board_poses_from_images(images, camera, target)
        m_ids = tuple(sorted(bp.poses))
        meas = np.array([bp.poses[i] for i in m_ids]).reshape(-1, 4, 4)
    else:
        m_ids, meas = measured(positions if setup == "tracker" else target_poses)
    Q, N, ids = _paired_by_id(log, m_ids, meas, "kinematic calibration", 12, None)
    assert log.ids is not None
    _warn_unpaired(log.ids, m_ids, "position" if setup == "tracker" else "board pose")
    r.check_joints(Q)
    _warn_if_sweeps(Q)
    X0, Z0 = nominal_handeye(r, Q, N, setup)
    res = calibrate_kinematics(setup, r.table, Q, N, X0, Z0, params=params or DELTA_NAMES)
    held = held_c = None
    if folds >= 2:
        held = heldout_errors(setup, r.table, Q, N, X0, Z0, folds=folds)
        held_c = heldout_errors(setup, r.table, Q, N, X0, Z0, folds=folds, by="cluster")
    test = None
    if test_set is not None:
        from calibkit.kincal import session_errors

        Qt, Nt = test_set
        nom, cal = session_errors(setup, r.table, res, X0, Qt, Nt)
        test = (nom, cal, len(Qt))
    return KinematicRun(r, ids, (X0, Z0), res, held, test, held_c)


def _kinematic_setup(
    setup: str | None,
    target_poses: Any,
    images: Any,
    positions: Any,
    test_poses: Any,
    test_positions: Any,
) -> str:
    """The setup of a kinematic calibration from what was measured: board poses (as given)
    or tracker positions (``tracker``); every wrong combination named."""
    sources = [n for n, v in (("--target-poses", target_poses), ("--images", images), ("--positions", positions)) if v is not None]  # fmt: skip
    if len(sources) != 1:
        raise InputError(
            "give the measurements as --target-poses (board poses), --images with --camera and "
            "--target, or --positions (a tracker's point per station)"
            + (f"; got {' and '.join(sources)}" if sources else "")
        )
    if positions is not None:
        if setup not in (None, "tracker"):
            raise InputError(
                f"--positions are points measured by a fixed tracker; --setup {setup} is for board poses"
            )
        if test_poses is not None:
            raise InputError("with --positions the test session is --test-positions")
        return "tracker"
    if setup is None:
        raise InputError("board poses need --setup eye-in-hand or eye-to-hand")
    if test_positions is not None:
        raise InputError("--test-positions goes with --positions")
    return setup


def _warn_unpaired(joint_ids: Sequence[str], measured_ids: Sequence[str], what: str) -> None:
    """Measurements without joint values and joint rows without a measurement are named
    (left out, never dropped silently)."""
    import warnings

    from calibkit.errors import CalibkitWarning

    where, joints = set(measured_ids), set(joint_ids)
    for text, lone in (
        (f"{what}(s) have no joint values", [i for i in measured_ids if i not in joints]),
        (f"joint row(s) have no {what}", [i for i in joint_ids if i not in where]),
    ):
        if lone:
            shown = ", ".join(lone[:5]) + (", …" if len(lone) > 5 else "")
            warnings.warn(
                f"{len(lone)} {text} and are left out (ids {shown})", CalibkitWarning, stacklevel=3
            )


def _paired_by_id(
    log: Any, ids: Sequence[str], values: Any, what: str, need: int, source: str | None
) -> tuple[Any, Any, tuple[str, ...]]:
    """Joint values (table units) and measurements (board poses or points, ``values``
    in the order of ``ids``) of the stations in both, paired by id: (Q, N, ids); at least
    ``need`` of them."""
    import numpy as np

    if log.ids is None:
        raise InputError(
            f"{what} pairs joints and measurements by id: the joint log needs an id column"
        )
    where = {i: k for k, i in enumerate(ids)}
    pairs = [(k, where[i]) for k, i in enumerate(log.ids) if i in where]
    if len(pairs) < need:
        pre = f"{source}: " if source else ""
        hint = " (30-50 recommended)" if need >= 12 else ""
        raise InputError(
            f"{pre}{len(pairs)} stations have both joint values and a measurement; {what} needs "
            f"at least {need}{hint}"
        )
    Q = log.q[[a for a, _ in pairs]]
    N = np.asarray(values)[[b for _, b in pairs]]
    return Q, N, tuple(log.ids[a] for a, _ in pairs)


#: Joint excursion (rad / m) from the median configuration that counts as moving a joint.
SWEEP_MOVE = 0.01
#: Share of stations moving one joint at most above which the stations are sweeps.
SWEEP_SHARE = 0.6


def _sweep_pattern(Q: Any) -> tuple[Any, Any, bool]:
    """Each station's joint excursions from the median configuration (n, joints), which
    of them move (more than :data:`SWEEP_MOVE`), and whether the stations are single-joint
    sweeps (at least :data:`SWEEP_SHARE` of them move one joint at most)."""
    import numpy as np

    dev = np.abs(Q - np.median(Q, axis=0))
    moved = dev > SWEEP_MOVE
    return dev, moved, bool((moved.sum(axis=1) <= 1).mean() >= SWEEP_SHARE)


def _warn_if_sweeps(Q: Any) -> None:
    """Stations that are single-joint sweeps around one configuration never move joints
    together: a within-session held-out check then flatters the calibration (a real arm:
    53 % of the error removed in-session, 4 % on a second session)."""
    import warnings

    from calibkit.errors import CalibkitWarning

    _, moved, sweeps = _sweep_pattern(Q)
    if sweeps:
        single = int((moved.sum(axis=1) <= 1).sum())
        warnings.warn(
            f"{single} of {len(Q)} stations move one joint only from a common configuration "
            "(single-joint sweeps): joints are never excited together, so errors that show only "
            "in combination stay hidden and the k-fold held-out check is optimistic; add "
            "stations that move several joints at once, and check on a second session "
            "(--test-joints, --test-target-poses)",
            CalibkitWarning,
            stacklevel=2,
        )
