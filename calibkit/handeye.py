"""Hand-eye calibration: eye-in-hand (``T_ee_cam``) and eye-to-hand (``T_base_cam``).

Every station gives a robot pose ``T_base_ee`` and a board pose ``T_cam_target``.
Both setups are written as one equation per station with a constant right side,

* eye-in-hand: ``T_base_ee · X · T_cam_target = Z`` with ``X = T_ee_cam``, ``Z = T_base_target``;
* eye-to-hand: ``T_ee_base · X · T_cam_target = Z`` with ``X = T_base_cam``, ``Z = T_ee_target``,

i.e. ``M_i X N_i = Z``. Pairs of stations give the classic ``A X = X B`` with
``A = M_j⁻¹ M_i`` and ``B = N_j N_i⁻¹``.

Solvers (``method``):

* ``refine`` (default for image input) — the reprojection error of every board corner
  minimised over X, Z and a small correction of each robot pose, with closed-form
  Jacobians (held equal to casadi's automatic derivatives by the tests); corner and
  robot noise estimated as variance components
  (:func:`refine_reprojection`), started from ``azb``.
* ``tsai`` — Tsai & Lenz (1989) from the paper: modified Rodrigues vectors, rotation by
  linear least squares, then translation by linear least squares; over all pairs.
* ``lsq`` — least-squares ``AX = XB``: rotation as the quaternion eigen-solution of
  ``Σ‖q_A ⊗ q_X − q_X ⊗ q_B‖²``, translation by linear least squares, then iterative
  refinement of ``Σ‖A_i X − X B_i‖_F²`` on SE(3).
* ``azb`` (default for pose input) — robot-world-hand-eye: X and Z estimated together
  from the absolute poses, minimising ``Σ ‖log(Z⁻¹ M_i X N_i)‖²`` with rotation and
  translation weighted by their noise levels, which are re-estimated from the residuals
  (variance components) until they settle.
* ``cv-tsai``, ``park``, ``horaud``, ``andreff``, ``daniilidis`` — OpenCV's
  ``calibrateHandEye`` for comparison.

Before solving, the motion set is diagnosed (too few stations, small rotations, all
rotation axes parallel, rotations near 180°) and stations whose motions contradict the
others are removed by a consensus test on the screw invariants (rotation angle and
translation along the screw axis are the same for ``A`` and ``B`` whatever X is).
After solving: per-station residuals, covariance of X, leave-one-out verification.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from calibkit._blas import single_threaded_blas
from calibkit.camera import CameraModel
from calibkit.errors import DegenerateError, InputError
from calibkit.geometry import (
    average_transforms,
    check_transform,
    invert_transform,
    make_transform,
    matrix_from_rotvec,
    quat_xyzw_from_matrix,
    rotation_angle,
    rotvec_from_matrix,
    skew,
    transform_distance,
    transform_from_rotvec,
)
from calibkit.io import PoseTable
from calibkit.results import (
    DroppedStation,
    ExcludedStation,
    FixedTransformSpread,
    FramedTransform,
    HandEyeCheck,
    HandEyeResult,
    MotionDiagnostics,
    Record,
    Spread,
    StationCheck,
    StationResidual,
    Verification,
    array_field,
    handeye_frame_names,
)
from calibkit.targets import TargetSpec

__all__ = [
    "METHODS",
    "SETUPS",
    "BoardCorners",
    "BoardPoses",
    "HandEyeResult",
    "Station",
    "StationMatch",
    "board_poses_from_images",
    "calibrate_handeye",
    "diagnose_motions",
    "match_stations",
    "read_handeye_file",
]

log = logging.getLogger(__name__)

SETUPS = ("eye-in-hand", "eye-to-hand")
OPENCV_METHODS = {
    "cv-tsai": "CALIB_HAND_EYE_TSAI",
    "park": "CALIB_HAND_EYE_PARK",
    "horaud": "CALIB_HAND_EYE_HORAUD",
    "andreff": "CALIB_HAND_EYE_ANDREFF",
    "daniilidis": "CALIB_HAND_EYE_DANIILIDIS",
}
METHODS = ("refine", "azb", "lsq", "tsai", *OPENCV_METHODS)
#: RMS pose residual (mm, deg) beyond which a hand-eye solution is not noise but a
#: mistake: calibrated robots and cameras agree to a few millimetres and tenths of a degree.
PLAUSIBLE_RESIDUAL = (25.0, 3.0)
#: Median station distances, m: the flange from the robot base, the board from the camera.
POSE_RANGE_M = (0.02, 20.0)


#: Names of X and Z for a setup (see :func:`calibkit.results.handeye_frame_names`).
frame_names = handeye_frame_names


def handeye_document(path: Any) -> Any:
    """The parsed hand-eye file: its YAML document, or the document a hand-eye CSV stands
    for (see :func:`read_handeye_file`)."""
    from calibkit.io import read_yaml

    return _handeye_csv(path) if str(path).lower().endswith(".csv") else read_yaml(path)


def _handeye_csv(path: Any) -> dict[str, Any]:
    """A hand-eye CSV (see :func:`read_handeye_file`) as the YAML document it stands for."""
    from calibkit.io import read_poses_csv

    table = read_poses_csv(path)
    names = {"T_ee_cam": "eye-in-hand", "T_base_cam": "eye-to-hand"}
    if table.ids is None or not any(i in names for i in table.ids):
        raise InputError(
            f"{path}: a hand-eye CSV names its transforms in an id column: T_ee_cam (eye-in-hand) or "
            "T_base_cam (eye-to-hand), e.g. id,x_m,y_m,z_m,qx,qy,qz,qw or id,m00,…,m33"
        )
    found = {names[i] for i in table.ids if i in names}
    if len(found) > 1:
        raise InputError(f"{path}: holds both T_ee_cam and T_base_cam; one setup per file")
    doc: dict[str, Any] = {"kind": "handeye", "setup": found.pop()}
    for i, T in table.by_id().items():
        doc[i] = {"matrix": T.tolist()}
    return doc


def read_handeye_file(
    path: Any,
    *,
    kinds: Sequence[str] = ("handeye",),
    setup: str | None = None,
    fixed: bool = False,
) -> tuple[str, np.ndarray, dict[str, Any]]:
    """Read a hand-eye result file: ``(setup, T, entry)`` with ``T`` the camera transform
    (``T_ee_cam`` eye-in-hand, ``T_base_cam`` eye-to-hand) or, with ``fixed``, the board's
    (``T_base_target`` / ``T_ee_target``), validated as a rigid transform; ``entry`` is its
    mapping (frame names). ``kinds`` lists the accepted ``kind`` values; ``setup``, when
    given, is required.

    Besides calibkit's YAML (each transform as ``matrix`` and/or ``translation_m`` +
    ``quaternion_xyzw``), a pose CSV is read whose ``id`` column names the transforms
    (``T_ee_cam`` or ``T_base_cam``, optionally ``T_base_target`` / ``T_ee_target``) in
    any pose-CSV form: ``x_m … qw`` or the 16 columns ``m00 … m33``.
    """
    from calibkit.results import FramedTransform

    doc = handeye_document(path)
    if not isinstance(doc, dict) or doc.get("kind") not in kinds:
        raise InputError(f"{path}: not a calibkit hand-eye result (kind: {' or '.join(kinds)})")
    found = doc.get("setup")
    if found not in SETUPS:
        raise InputError(f"{path}: unknown setup {found!r}")
    if setup is not None and found != setup:
        raise InputError(f"{path}: expected an {setup} result, this one is {found}")
    x_name, z_name = frame_names(found)
    key = z_name if fixed else x_name
    entry = doc.get(key)
    if doc.get("kind") == "synth_handeye" and isinstance(entry, list):
        entry = {"matrix": entry}  # the truth.yaml of calibkit synth handeye: bare matrices
    if not isinstance(entry, dict):
        raise InputError(f"{path}: missing {key} (matrix, or translation_m + quaternion_xyzw)")
    # numeric, 4x4, finite and rigid, each with its own message; matrix and quaternion agree
    T = FramedTransform.from_dict(entry, source=f"{path}: {key}").T
    # A camera (eye-in-hand) or board (eye-to-hand) on the flange is within 2 m of it; a
    # fixed camera or board within a robot cell of the base.
    on_flange = (found == "eye-in-hand") != fixed
    limit = 2.0 if on_flange else POSE_RANGE_M[1]
    d = float(np.linalg.norm(T[:3, 3]))
    if d > limit:
        raise InputError(
            f"{path}: {key} translation is {d:.4g} m, more than a {'flange mount' if on_flange else 'robot cell'} "
            f"can be ({limit:g} m): translation_m must be metres (is it in millimetres?)"
        )
    return found, T, entry


@dataclass(frozen=True, eq=False)
class Station(Record):
    """One robot pose and the board pose seen at it."""

    id: str
    T_base_ee: np.ndarray = array_field(shape=(4, 4))
    T_cam_target: np.ndarray = array_field(shape=(4, 4))


# --------------------------------------------------------------------------- stations from inputs


@dataclass(frozen=True, eq=False)
class BoardCorners(Record):
    """The board corners seen at one station: board points (n, 3) m and pixels (n, 2)."""

    object_points: np.ndarray = array_field(shape=(-1, 3))
    image_points: np.ndarray = array_field(shape=(-1, 2))


class BoardPoses(NamedTuple):
    """Board poses from images: ``T_cam_target`` per image stem, the images without one
    (and why), the camera used and the corners seen in each image."""

    poses: dict[str, np.ndarray]
    failures: list[DroppedStation]
    camera: CameraModel
    corners: dict[str, BoardCorners]


def board_poses_from_images(
    images: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    camera: str | os.PathLike[str] | CameraModel,
    target: str | os.PathLike[str] | TargetSpec,
    *,
    jobs: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> BoardPoses:
    """Detect the board in each image and solve its pose ``T_cam_target`` (PnP on the
    undistorted points, refined by Levenberg–Marquardt). An image without a pose is a
    failure with its reason (board not found, only a partial checkerboard, …)."""
    from calibkit.camera import load_camera, solve_board_pose
    from calibkit.detect import detect_images, list_images
    from calibkit.targets import load_target

    cam = camera if isinstance(camera, CameraModel) else load_camera(camera)
    cam_src = "the camera" if isinstance(camera, CameraModel) else f"camera {camera}"
    spec = target if isinstance(target, TargetSpec) else load_target(target)
    files = list_images(images) if isinstance(images, (str, os.PathLike)) else list(images)
    det = detect_images(files, spec, n_jobs=jobs, progress=progress)
    poses: dict[str, np.ndarray] = {}
    failures = [DroppedStation(f.name, f.reason) for f in det.failures]
    corners = {}
    for v in det.views:
        if v.local_ids:
            failures.append(DroppedStation(v.name, "only a partial checkerboard (no board pose); use ChArUco for partial views"))  # fmt: skip
            continue
        if v.image_size != cam.size:
            raise InputError(
                f"image {v.name} is {v.image_size[0]}x{v.image_size[1]}, {cam_src} is {cam.width}x{cam.height}"
            )
        try:
            poses[v.name] = solve_board_pose(
                cam, v.object_points, v.image_points, square_marker=spec.type == "aruco_marker"
            )
        except DegenerateError as exc:
            failures.append(DroppedStation(v.name, str(exc)))
            continue
        corners[v.name] = BoardCorners(object_points=v.object_points, image_points=v.image_points)
    return BoardPoses(poses, failures, cam, corners)


class StationMatch(NamedTuple):
    """Stations matched by id, and the robot poses that found no board pose."""

    stations: list[Station]
    unmatched: list[str]


def match_stations(
    robot: PoseTable,
    target: Mapping[str, np.ndarray],
    *,
    robot_source: str = "robot poses",
    target_source: str = "board poses",
) -> StationMatch:
    """Stations from robot poses (``T_base_ee``) and board poses ``{id: T_cam_target}``.

    With an ``id`` column the robot poses are matched by id (a board pose without a robot
    pose is an error; a robot pose without a board pose is listed in ``unmatched``);
    without one, row order matches the board poses sorted by id, and the counts must agree.
    """
    if robot.ids is None:
        if len(robot) != len(target):
            raise InputError(
                f"{robot_source} has {len(robot)} poses and no id column, {target_source} gives {len(target)} board poses: add an id column to match stations"
            )
        keys = sorted(target)
        return StationMatch(
            [
                Station(id=k, T_base_ee=robot.T[i], T_cam_target=target[k])
                for i, k in enumerate(keys)
            ],
            [],
        )
    rid = list(robot.ids)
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
    return StationMatch(stations, [i for i in rid if i not in target])


# --------------------------------------------------------------------------- equations


def _MN(setup: str, stations: Sequence[Station]) -> tuple[np.ndarray, np.ndarray]:
    if setup not in SETUPS:
        raise InputError(f"unknown setup {setup!r}; use eye-in-hand or eye-to-hand")
    M = np.array([s.T_base_ee for s in stations])
    if setup == "eye-to-hand":
        M = invert_transform(M)
    N = np.array([s.T_cam_target for s in stations])
    return M, N


#: Station pairs the closed forms and the consensus screens use at most: all n(n − 1)/2
#: up to 250 stations; beyond, a fixed random subset (each station still in ~2 · MAX / n
#: pairs), so thousands of stations (a pose stream) cost seconds and megabytes, not
#: minutes and gigabytes.
MAX_PAIRS = 31_125


def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of ``n`` stations: all of them, or :data:`MAX_PAIRS` drawn
    without replacement by a generator seeded with ``n`` (the same stations, the same pairs)."""
    i, j = np.triu_indices(n, 1)
    if len(i) <= MAX_PAIRS:
        return i, j
    pick = np.sort(np.random.default_rng(n).choice(len(i), MAX_PAIRS, replace=False))
    return i[pick], j[pick]


def _AB(
    M: np.ndarray, N: np.ndarray, i: np.ndarray, j: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    A = invert_transform(M[j]) @ M[i]
    B = N[j] @ invert_transform(N[i])
    return A, B


# --------------------------------------------------------------------------- diagnostics


def _axis_name(v: np.ndarray) -> str:
    k = int(np.argmax(np.abs(v)))
    return "xyz"[k] if abs(v[k]) > 0.8 else f"[{v[0]:.2f}, {v[1]:.2f}, {v[2]:.2f}]"


def diagnose_motions(
    setup: str, stations: Sequence[Station], *, ids: Sequence[str] | None = None
) -> MotionDiagnostics:
    """Check that the stations can determine X; raise :class:`DegenerateError` with a remedy
    when they cannot, and warn when they barely can."""
    n = len(stations)
    names = ", ".join(s.id for s in stations)
    if n < 3:
        raise DegenerateError(
            f"hand-eye calibration needs at least 3 stations, got {n} ({names}); record more stations"
        )
    M, N = _MN(setup, stations)
    i, j = _pairs(n)
    A, B = _AB(M, N, i, j)
    robot_deg = float(np.degrees(rotation_angle(A[:, :3, :3]).max()))
    w = rotvec_from_matrix(B[:, :3, :3])  # camera-frame rotation vectors of the motions
    ang = np.linalg.norm(w, axis=1)
    max_deg = float(np.degrees(ang.max()))
    if robot_deg < 3.0:
        seen = (
            f"; yet the board poses rotate by up to {max_deg:.0f}°, so robot and board poses are "
            "not of the same stations"
            if max_deg > 10.0
            else ""
        )
        raise DegenerateError(
            f"the robot poses differ by pure translation (largest relative rotation {robot_deg:.2f}°): "
            f"the hand-eye rotation is undetermined{seen}; add stations rotated by 30° or more about "
            "two different axes"
        )
    if max_deg < 3.0:
        raise DegenerateError(
            f"the stations differ by pure translation (largest relative rotation {max_deg:.2f}°): the hand-eye rotation "
            "is undetermined; add stations rotated by 30° or more about two different axes"
        )
    # Spread of rotation axes: singular values of the stacked unit axes, weighted by sin(angle)
    u = w / np.maximum(ang, 1e-12)[:, None]
    wt = np.sin(np.minimum(ang, np.pi - 1e-9))
    _sv_u, sv, Vt = np.linalg.svd(u * wt[:, None], full_matrices=False)
    sv = sv / np.sqrt(max(len(u), 1))
    cond = float(sv[0] / max(sv[1], 1e-12))
    weakest = Vt[-1]
    if sv[1] < 0.02 * sv[0]:
        raise DegenerateError(
            f"all relative rotations are about one axis (camera-frame axis {_axis_name(Vt[0])}; stations {names}): "
            f"X is undetermined along it; add stations rotated about the camera's {_axis_name(Vt[1])} axis by 30° or more"
        )
    warnings = []
    if sv[2] < 0.15 * sv[0] or sv[1] < 0.15 * sv[0]:
        warnings.append(
            f"poorly conditioned motions (rotation-axis spread {sv[0]:.2f}/{sv[1]:.2f}/{sv[2]:.2f}): "
            f"add stations rotated about the camera's {_axis_name(weakest)} axis by 30° or more"
        )
    near = int(np.sum(ang > np.radians(170)))
    # Left out quietly while they are few: random station orientations put a few percent
    # of the pairs beyond 170° (6 of 105 on a clean 15-station rehearsal) and cost nothing.
    if near > 0.2 * len(ang):
        warnings.append(
            f"{near} of {len(ang)} station pairs differ by more than 170° (screw axis ill-defined); they are "
            "left out of the closed forms: rotate less between some stations (30-90°)"
        )
    if max_deg < 20:
        warnings.append(
            f"largest relative rotation is {max_deg:.1f}°: rotations of 30–90° between stations determine X far better"
        )
    if n < 8:
        warnings.append(f"only {n} stations; 15–30 make the estimate and its verification reliable")
    return MotionDiagnostics(
        n_stations=n,
        max_relative_rotation_deg=max_deg,
        rotation_axis_singular_values=tuple(float(x) for x in sv),
        condition=cond,
        weakest_rotation_axis_cam=tuple(float(x) for x in weakest),
        pairs_near_180_deg=near,
        warnings=tuple(warnings),
    )


def consensus_outliers(
    setup: str,
    stations: Sequence[Station],
    *,
    k: float = 4.0,
    angle_floor_deg: float = 0.3,
    pitch_floor_mm: float = 3.0,
) -> tuple[list[int], dict[str, np.ndarray]]:
    """Stations whose motions violate the screw invariants of the others.

    For every pair the rotation angles of ``A`` and ``B`` agree, and so do the
    translations along their screw axes, whatever X is. A station whose median
    disagreement with the others exceeds ``k`` robust σ (and the floors) is removed,
    worst first, until none is left. Returns the removed indices and the per-station
    median disagreements (deg, mm) before removal.
    """
    n = len(stations)
    M, N = _MN(setup, stations)
    i, j = _pairs(n)
    A, B = _AB(M, N, i, j)
    wa, wb = rotvec_from_matrix(A[:, :3, :3]), rotvec_from_matrix(B[:, :3, :3])
    ta, tb = np.linalg.norm(wa, axis=1), np.linalg.norm(wb, axis=1)
    e_ang = np.degrees(np.abs(ta - tb))
    ok = (ta > np.radians(5)) & (ta < np.radians(175))
    na = wa / np.maximum(ta, 1e-12)[:, None]
    nb = wb / np.maximum(tb, 1e-12)[:, None]
    e_pitch = 1000 * np.abs(
        np.einsum("ij,ij->i", na, A[:, :3, 3]) - np.einsum("ij,ij->i", nb, B[:, :3, 3])
    )
    e_pitch[~ok] = np.nan
    active = list(range(n))
    removed: list[int] = []
    med_a0 = med_p0 = None
    while len(active) > 3:
        act = np.zeros(n, bool)
        act[active] = True
        pm = act[i] & act[j]
        ea, ep = e_ang[pm], e_pitch[pm]
        sa = max(1.4826 * np.nanmedian(ea), angle_floor_deg / k)
        sp = (
            max(1.4826 * np.nanmedian(ep), pitch_floor_mm / k)
            if np.any(np.isfinite(ep))
            else np.inf
        )
        med_a = np.full(n, np.nan)
        med_p = np.full(n, np.nan)
        for s in active:
            sel = pm & ((i == s) | (j == s))
            med_a[s] = np.nanmedian(e_ang[sel])
            med_p[s] = np.nanmedian(e_pitch[sel]) if np.any(np.isfinite(e_pitch[sel])) else 0.0
        if med_a0 is None:
            med_a0, med_p0 = med_a.copy(), med_p.copy()
        score = np.fmax(med_a / sa, med_p / sp)  # NaN only for removed stations
        worst = int(np.argmax(np.where(act & np.isfinite(score), score, -np.inf)))
        if score[worst] <= k:
            break
        removed.append(worst)
        active.remove(worst)
    assert med_a0 is not None and med_p0 is not None
    return removed, {"angle_deg": med_a0, "pitch_mm": med_p0}


def _chi2_6_quantile(p: float) -> float:
    """Quantile of χ² with 6 degrees of freedom, from its closed-form survival function
    e^(−x/2) (1 + x/2 + x²/8) by bisection (scipy.stats costs half a second to import)."""
    lo, hi = 0.0, 200.0
    for _ in range(100):
        x = 0.5 * (lo + hi)
        if np.exp(-x / 2) * (1 + x / 2 + x * x / 8) > 1.0 - p:
            lo = x
        else:
            hi = x
    return 0.5 * (lo + hi)


#: Random subsets the residual consensus draws at least (then as many as its inlier share needs).
MIN_HYPOTHESES = 8
#: Tail probability of the χ²₆ score beyond which a station is excluded. The score's tails
#: are heavier than χ²₆ (the noise at the board is anisotropic — depth against lateral,
#: rotation levered into translation — and σ comes from one set's median): at 1e-4, 5–7 %
#: of clean 15-station sets lost a station (0.5 % per station, 50× nominal); at 1e-6,
#: 0.7–2 % (benchmarks/handeye_corrupted.py, seeds 555 and 777, 150 sets each), every
#: corrupted station (2–5°, 10–30 mm against 0.3° / 2 mm noise) still excluded in
#: 149–150 of 150 sets.
P_OUTLIER = 1e-6


def _median_sigma(t: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """Noise σ per axis (mm, deg) from the median residual norms (χ with 3 dof: 1.538 σ)."""
    return max(float(np.median(t)) / 1.5382, 1e-6), max(float(np.median(r)) / 1.5382, 1e-9)


def _inlier_share(t: np.ndarray, r: np.ndarray, limit: float) -> float:
    """Share of stations a solution's residuals (mm, deg) agree with: χ²₆ score within
    ``limit``, σ per axis from :func:`_median_sigma`."""
    sig_t, sig_r = _median_sigma(t, r)
    return float(np.mean((t / sig_t) ** 2 + (r / sig_r) ** 2 <= limit))


def _subsets_needed(w: float, m: int, p_fail: float) -> int:
    """Random m-subsets to draw so that one holds only agreeing stations (share ``w``)
    with probability 1 − ``p_fail`` (the RANSAC count log p / log(1 − wᵐ))."""
    good = w**m
    if good >= 1.0 - 1e-12:
        return 1
    if good <= 1e-12:
        return 1 << 30
    return int(np.ceil(np.log(p_fail) / np.log1p(-good)))


def residual_outliers(
    setup: str,
    stations: Sequence[Station],
    *,
    n_hypotheses: int = 64,
    p_false: float = 1e-4,
    p_outlier: float = P_OUTLIER,
    seed: int = 0,
) -> tuple[list[int], np.ndarray, tuple[float, float]]:
    """Stations whose pose residual contradicts a consensus solution of the others.

    A least-median-of-squares search over random half-size subsets (closed-form AX = ZB
    per subset) finds the solution most stations agree with; each station's residual
    ``Z⁻¹ M_i X N_i`` (translation mm at the board, rotation deg) is scored in units of
    the noise σ of the agreeing stations, χ² with 6 degrees of freedom (the search draws
    at least :data:`MIN_HYPOTHESES` subsets, and stops once the best solution's share of
    agreeing stations says an all-agreeing subset was drawn with 1 − ``p_false``, at
    most ``n_hypotheses``); stations beyond
    the ``1 − p_outlier`` quantile (:data:`P_OUTLIER`) are removed and the solution refitted, until stable.
    At most ⌊(n − 1) / 2⌋ stations are removed. Returns the removed indices, every
    station's score √χ² (σ units) and the noise σ (mm, deg per axis) of the kept ones.
    """
    n = len(stations)
    M, N = _MN(setup, stations)

    def fit(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        i, j = _pairs(len(idx))
        A, B = _AB(M, N, idx[i], idx[j])
        ang = rotation_angle(A[:, :3, :3])
        good = (ang > np.radians(2)) & (ang < np.radians(170))
        if good.sum() < 3:
            return None
        X = _lsq_closed(A[good], B[good])
        return X, _Z_from_X(M[idx], N[idx], X)

    def resid(sol: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        er, et = _pose_residuals(M, N, *sol)
        return 1000 * np.linalg.norm(et, axis=1), np.degrees(np.linalg.norm(er, axis=1))

    everyone = np.arange(n)
    full = fit(everyone)
    if full is None:
        return [], np.zeros(n), (float("nan"), float("nan"))
    t0, r0 = resid(full)
    st, sr = max(float(np.median(t0)), 1e-6), max(float(np.median(r0)), 1e-9)
    rng = np.random.default_rng(seed)
    m = max(5, (n + 1) // 2)
    best, best_cost = full, float(np.median((t0 / st) ** 2 + (r0 / sr) ** 2))
    limit = _chi2_6_quantile(1.0 - p_outlier)
    needed = _subsets_needed(_inlier_share(t0, r0, limit), m, p_false)
    for k in range(n_hypotheses):
        if k >= max(MIN_HYPOTHESES, needed):
            break  # adaptive stop: an all-agreeing subset has been drawn with 1 − p_false
        sol = fit(np.sort(rng.choice(n, size=m, replace=False)))
        if sol is None:
            continue
        t, r = resid(sol)
        cost = float(np.median((t / st) ** 2 + (r / sr) ** 2))
        if cost < best_cost:
            best, best_cost = sol, cost
            needed = _subsets_needed(_inlier_share(t, r, limit), m, p_false)
    t, r = resid(best)
    sig_t, sig_r = _median_sigma(t, r)  # the consensus's noise per axis
    cap = (n - 1) // 2
    removed: list[int] = []
    for _ in range(6):
        score = (t / sig_t) ** 2 + (r / sig_r) ** 2
        order = [int(k) for k in np.argsort(-score) if score[k] > limit][:cap]
        if sorted(order) == sorted(removed):
            break
        removed = order
        keep = np.setdiff1d(everyone, removed)
        sol = fit(keep)
        if sol is None:
            break
        t, r = resid(sol)
        # Residual degrees of freedom: 6 per kept station less the 12 of X and Z, shared.
        dof = max(3.0 * len(keep) - 6.0, 1.0)
        sig_t = max(float(np.sqrt(np.sum(t[keep] ** 2) / dof)), 1e-6)
        sig_r = max(float(np.sqrt(np.sum(r[keep] ** 2) / dof)), 1e-9)
    score = (t / sig_t) ** 2 + (r / sig_r) ** 2
    return sorted(removed), np.sqrt(score), (sig_t, sig_r)


# --------------------------------------------------------------------------- closed forms


def _tsai_lenz(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Tsai & Lenz (1989): with modified Rodrigues vectors P = 2 sin(θ/2) n of the motions,
    ``skew(P_A + P_B) P'_X = P_B − P_A`` gives ``P'_X`` (= tan(θ_X/2) n_X up to scale 1/2)
    by least squares; then ``(R_A − I) t_X = R_X t_B − t_A``."""
    qa, qb = quat_xyzw_from_matrix(A[:, :3, :3]), quat_xyzw_from_matrix(B[:, :3, :3])
    Pa, Pb = 2 * qa[:, :3], 2 * qb[:, :3]  # 2 sin(θ/2) n (w >= 0)
    S = skew(Pa + Pb).reshape(-1, 3)
    Pp = np.linalg.lstsq(S, (Pb - Pa).reshape(-1), rcond=None)[0]
    Pc = 2 * Pp / np.sqrt(1 + Pp @ Pp)
    n2 = Pc @ Pc
    R = (1 - n2 / 2) * np.eye(3) + 0.5 * (np.outer(Pc, Pc) + np.sqrt(max(4 - n2, 0.0)) * skew(Pc))
    return make_transform(R, _translation_lsq(A, B, R))


def _translation_lsq(A: np.ndarray, B: np.ndarray, R: np.ndarray) -> np.ndarray:
    C = (A[:, :3, :3] - np.eye(3)).reshape(-1, 3)
    d = (np.einsum("ij,nj->ni", R, B[:, :3, 3]) - A[:, :3, 3]).reshape(-1)
    return np.linalg.lstsq(C, d, rcond=None)[0]


def _quat_left(q: np.ndarray) -> np.ndarray:
    """L(q) with q ⊗ p = L(q) p, quaternions [x, y, z, w]."""
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([w, -z, y, x], -1),
            np.stack([z, w, -x, y], -1),
            np.stack([-y, x, w, z], -1),
            np.stack([-x, -y, -z, w], -1),
        ],
        axis=-2,
    )


def _quat_right(q: np.ndarray) -> np.ndarray:
    """R(q) with p ⊗ q = R(q) p, quaternions [x, y, z, w]."""
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([w, z, -y, x], -1),
            np.stack([-z, w, x, y], -1),
            np.stack([y, -x, w, z], -1),
            np.stack([-x, -y, -z, w], -1),
        ],
        axis=-2,
    )


def _lsq_closed(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Quaternion eigen-solution of the rotation, then translation by linear least squares."""
    qa, qb = quat_xyzw_from_matrix(A[:, :3, :3]), quat_xyzw_from_matrix(B[:, :3, :3])
    D = _quat_left(qa) - _quat_right(qb)
    _vals, vecs = np.linalg.eigh(np.einsum("nki,nkj->ij", D, D))
    from calibkit.geometry import matrix_from_quat_xyzw

    R = matrix_from_quat_xyzw(vecs[:, 0])
    return make_transform(R, _translation_lsq(A, B, R))


def _refine_axxb(A: np.ndarray, B: np.ndarray, X0: np.ndarray) -> np.ndarray:
    """Iterative minimisation of ``Σ‖A_i X − X B_i‖_F²`` over X ∈ SE(3) (local rotation
    vector): Levenberg–Marquardt with a central-difference Jacobian of the 6 unknowns (no
    scipy.optimize: its import alone cost 0.6 s per run)."""

    def X_of(p: np.ndarray) -> np.ndarray:
        return make_transform(X0[:3, :3] @ matrix_from_rotvec(p[:3]), X0[:3, 3] + p[3:])

    def res(p: np.ndarray) -> np.ndarray:
        X = X_of(p)
        return (A @ X - X @ B)[:, :3, :].reshape(-1)

    p = np.zeros(6)
    r = res(p)
    cost, lam = float(r @ r), 1e-6
    for _ in range(100):
        J = np.empty((r.size, 6))
        for k in range(6):
            e = np.zeros(6)
            e[k] = 1e-7
            J[:, k] = (res(p + e) - res(p - e)) / 2e-7
        H, g = J.T @ J, J.T @ r
        while True:
            step = -np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-300), g)
            rn = res(p + step)
            new = float(rn @ rn)
            if new <= cost or lam > 1e10:
                break
            lam *= 10
        if new > cost:
            break
        p, r, lam = p + step, rn, max(lam / 10, 1e-12)
        done = cost - new <= 1e-14 * max(cost, 1e-300) or float(step @ step) < 1e-24
        cost = new
        if done:
            break
    return X_of(p)


def _opencv(setup: str, stations: Sequence[Station], method: str) -> np.ndarray:
    import cv2

    T_be = np.array([s.T_base_ee for s in stations])
    if setup == "eye-to-hand":
        T_be = invert_transform(T_be)
    N = np.array([s.T_cam_target for s in stations])
    R, t = cv2.calibrateHandEye(
        [m[:3, :3] for m in T_be],
        [m[:3, 3] for m in T_be],
        [m[:3, :3] for m in N],
        [m[:3, 3] for m in N],
        method=getattr(cv2, OPENCV_METHODS[method]),
    )
    return make_transform(np.asarray(R), np.asarray(t).reshape(3))


# --------------------------------------------------------------------------- AX = ZB


def _Z_from_X(M: np.ndarray, N: np.ndarray, X: np.ndarray) -> np.ndarray:
    return average_transforms(M @ X @ N)


def _pose_residuals(
    M: np.ndarray, N: np.ndarray, X: np.ndarray, Z: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-station rotation (rad, 3) and translation (m, 3) of ``Z⁻¹ M_i X N_i``."""
    E = invert_transform(Z) @ M @ X @ N
    return rotvec_from_matrix(E[:, :3, :3]), E[:, :3, 3]


def _robot_M(setup: str, T_base_ee: np.ndarray) -> np.ndarray:
    return T_base_ee if setup == "eye-in-hand" else invert_transform(T_base_ee)


def _small(p: np.ndarray) -> np.ndarray:
    """Transforms (..., 4, 4) from small-motion 6-vectors [rotation vector (rad), translation (m)]."""
    return transform_from_rotvec(p[..., :3], p[..., 3:6])


class _Azb:
    """The joint X, Z errors-in-variables problem of :func:`_refine_azb`, solved by
    Levenberg–Marquardt on its arrowhead structure: 12 global unknowns (X, Z as small
    motions of X0, Z0) and 6 per station (the robot pose correction D_i), each station's
    residuals depending on the globals and its own D_i only. The station blocks are
    eliminated (Schur complement), so a step costs O(n) and a Jacobian 18 vectorised
    residual evaluations (forward differences, per-block)."""

    def __init__(
        self, setup: str, T_base_ee: np.ndarray, N: np.ndarray, X0: np.ndarray, Z0: np.ndarray
    ):
        self.setup, self.T, self.N, self.X0, self.Z0 = setup, T_base_ee, N, X0, Z0
        self.n = len(N)

    def XZ(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X, Z (..., 4, 4) at global parameters ``g`` (..., 12)."""
        return self.X0 @ _small(g[..., 0:6]), self.Z0 @ _small(g[..., 6:12])

    def camera(self, g: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Camera residuals (..., n, 6): rotation vector (rad) and translation (m) of the
        measured board pose against the one predicted through the chain, ``Z⁻¹ M X N``.
        ``g`` (..., 12) and ``d`` (..., n, 6) may carry a leading batch axis."""
        X, Z = self.XZ(g)
        M = _robot_M(self.setup, self.T @ _small(d))
        E = invert_transform(Z)[..., None, :, :] @ M @ X[..., None, :, :] @ self.N
        return np.concatenate([rotvec_from_matrix(E[..., :3, :3]), E[..., :3, 3]], axis=-1)

    def jacobian(self, g: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """d camera / d globals (n, 6, 12) and d camera / d own D_i (n, 6, 6)."""
        # Forward differences (the error, ~1e-8 relative, is far below what Gauss-Newton
        # steps or the covariance notice), all 18 perturbations in one batched evaluation.
        h = 1e-8
        G = np.repeat(g[None], 19, axis=0)
        G[1:13] += h * np.eye(12)
        Dd = np.repeat(d[None], 19, axis=0)
        Dd[13:19] += h * np.eye(6)[:, None, :]
        f = self.camera(G, Dd)
        Jg = ((f[1:13] - f[0]) / h).transpose(1, 2, 0)
        Jd = ((f[13:19] - f[0]) / h).transpose(1, 2, 0)
        return Jg, Jd

    def normal(
        self, g: np.ndarray, d: np.ndarray, sig: np.ndarray
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Cost and the normal-equation blocks at (g, d): A (n,6,12), B (n,6,6) the
        weighted Jacobians, e (n,6) the weighted camera residuals, Hdd (n,6,6), bd (n,6)."""
        wc = np.repeat([1 / sig[2], 1 / sig[3]], 3)
        wd = np.repeat([1 / sig[0], 1 / sig[1]], 3)
        Jg, Jd = self.jacobian(g, d)
        e = self.camera(g, d) * wc
        A, B = Jg * wc[None, :, None], Jd * wc[None, :, None]
        Hdd = np.einsum("nki,nkj->nij", B, B) + np.diag(wd**2)[None]
        bd = np.einsum("nki,nk->ni", B, e) + d * wd**2
        cost = float(np.sum(e**2) + np.sum((d * wd) ** 2))
        return cost, A, B, e, Hdd, bd, wd

    def cost(self, g: np.ndarray, d: np.ndarray, sig: np.ndarray) -> float:
        wc = np.repeat([1 / sig[2], 1 / sig[3]], 3)
        wd = np.repeat([1 / sig[0], 1 / sig[1]], 3)
        return float(np.sum((self.camera(g, d) * wc) ** 2) + np.sum((d * wd) ** 2))

    def schur(
        self, A: np.ndarray, B: np.ndarray, e: np.ndarray, Hdd: np.ndarray, bd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per-station reduced information s_i (n,12,12) and gradient c_i (n,12), their
        sums S and c, H_gd (n,12,6) and Hdd⁻¹."""
        Hgd = np.einsum("nki,nkj->nij", A, B)
        Hi = np.linalg.inv(Hdd)
        s_i = np.einsum("nki,nkj->nij", A, A) - Hgd @ Hi @ Hgd.transpose(0, 2, 1)
        c_i = np.einsum("nki,nk->ni", A, e) - np.einsum("nij,njk,nk->ni", Hgd, Hi, bd)
        return s_i, c_i, s_i.sum(axis=0), c_i.sum(axis=0), Hgd, Hi

    def solve(
        self, g: np.ndarray, d: np.ndarray, sig: np.ndarray, *, max_iter: int = 30
    ) -> tuple[np.ndarray, np.ndarray]:
        """Levenberg–Marquardt from (g, d) at fixed noise levels ``sig``."""
        lam = 1e-6
        cost, A, B, e, Hdd, bd, _ = self.normal(g, d, sig)
        for _ in range(max_iter):
            _, _, S, c, Hgd, _ = self.schur(A, B, e, Hdd, bd)
            while True:
                Dg = np.diag(np.diag(S)) * lam
                Ddd = Hdd + lam * np.einsum("nii->ni", Hdd)[:, :, None] * np.eye(6)[None]
                Hi = np.linalg.inv(Ddd)
                Sl = S + Dg + np.einsum("nij,njk,nlk->il", Hgd, np.linalg.inv(Hdd) - Hi, Hgd)
                cl = c + np.einsum("nij,njk,nk->i", Hgd, np.linalg.inv(Hdd) - Hi, bd)
                try:
                    dg = -np.linalg.solve(Sl, cl)
                except np.linalg.LinAlgError:
                    lam *= 10
                    if lam > 1e8:  # singular at every damping: stop where we are
                        new = np.inf
                        break
                    continue
                dd = -np.einsum("nij,nj->ni", Hi, bd + np.einsum("nji,j->ni", Hgd, dg))
                new = self.cost(g + dg, d + dd, sig)
                if new <= cost or lam > 1e8:
                    break
                lam *= 10
            if new > cost:
                break
            g, d = g + dg, d + dd
            gain = cost - new
            cost, A, B, e, Hdd, bd, _ = self.normal(g, d, sig)
            lam = max(lam / 10, 1e-9)
            if gain <= 1e-12 * max(cost, 1e-300):
                break
        return g, d


def _refine_azb(
    setup: str,
    T_base_ee: np.ndarray,
    N: np.ndarray,
    X0: np.ndarray,
    Z0: np.ndarray,
    *,
    max_rounds: int = 6,
    sig0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Joint X, Z as an errors-in-variables maximum-likelihood problem.

    Unknowns: X, Z and a small correction ``D_i`` of every robot pose
    (``T_base_ee,true = T_base_ee,meas · D_i``). Residuals: the board pose predicted
    through the chain vs the measured one (camera noise σ_cam), and the corrections
    themselves (robot-noise prior σ_robot). The four noise levels (rotation and
    translation of each) are re-estimated from the residuals by variance-component
    estimation (residual sum of squares over the group's redundancy) until they settle,
    so neither source has to be known in advance. ``info`` also holds what the
    leave-one-out needs (``_azb``: the problem, its solution and noise levels).
    """
    n = len(N)
    # robot rot, robot trans, camera rot, camera trans (rad, m)
    sig = (
        np.array([np.radians(0.05), 0.5e-3, np.radians(0.05), 0.5e-3])
        if sig0 is None
        else np.asarray(sig0, float)
    )
    prob = _Azb(setup, T_base_ee, N, X0, Z0)
    g, d = np.zeros(12), np.zeros((n, 6))
    floor = np.array([np.radians(1e-5), 1e-7, np.radians(1e-5), 1e-7])
    for _ in range(max_rounds):
        g, d = prob.solve(g, d, sig)
        _, A, B, e, Hdd, bd, wd = prob.normal(g, d, sig)
        _, _, S, _, Hgd, Hi = prob.schur(A, B, e, Hdd, bd)
        try:
            Cgg = np.linalg.inv(S)
        except np.linalg.LinAlgError:
            break
        # Redundancy of each residual group: Σ (1 − h_jj), h = diag(J C Jᵀ) per station block.
        Cgi = -Cgg @ Hgd @ Hi  # (n, 12, 6)
        Cii = Hi + Hi @ Hgd.transpose(0, 2, 1) @ Cgg @ Hgd @ Hi
        h_cam = (
            np.einsum("nki,ij,nkj->nk", A, Cgg, A)
            + 2 * np.einsum("nki,nij,nkj->nk", A, Cgi, B)
            + np.einsum("nki,nij,nkj->nk", B, Cii, B)
        )
        h_rob = np.einsum("nkk->nk", Cii) * wd[None] ** 2
        r_cam, r_rob = e, d * wd
        new = sig.copy()
        for k, (r, h, cols) in enumerate(
            ((r_rob, h_rob, slice(0, 3)), (r_rob, h_rob, slice(3, 6)),
             (r_cam, h_cam, slice(0, 3)), (r_cam, h_cam, slice(3, 6)))
        ):  # fmt: skip
            red = float(np.sum(1 - h[:, cols]))
            if red > 0.5:
                new[k] = sig[k] * np.sqrt(float(np.sum(r[:, cols] ** 2)) / red)
        new = np.maximum(new, floor)
        done = np.all(np.abs(new / sig - 1) < 0.05)
        sig = new
        if done:
            break
    g, d = prob.solve(g, d, sig)
    _, A, B, e, Hdd, bd, _ = prob.normal(g, d, sig)
    s_i, c_i, S, _, _, _ = prob.schur(A, B, e, Hdd, bd)
    try:
        cov = np.linalg.inv(S)
    except np.linalg.LinAlgError:
        cov = np.full((12, 12), np.nan)
    X, Z = prob.XZ(g)
    return (
        X,
        Z,
        {
            "sigma_robot_rot_deg": float(np.degrees(sig[0])),
            "sigma_robot_trans_mm": float(1000 * sig[1]),
            "sigma_camera_rot_deg": float(np.degrees(sig[2])),
            "sigma_camera_trans_mm": float(1000 * sig[3]),
            "covariance": cov,
            "_azb": (prob, g, d, sig, s_i, c_i, S),
        },
    )


def _azb_left_out(info: dict[str, Any], k: int) -> tuple[np.ndarray, np.ndarray]:
    """X, Z without station ``k``, from the full solution by one Newton step on the
    reduced (Schur) system: the remaining stations' gradient at the full optimum is −c_k,
    their information S − s_k. When station k moves the solution by more than 3σ the
    step is confirmed by a refit (warm-started) on the other stations."""
    prob, g, d, sig, s_i, c_i, S = info["_azb"]
    Sk = S - s_i[k]
    try:
        dg = -np.linalg.solve(Sk, c_i.sum(axis=0) - c_i[k])
    except np.linalg.LinAlgError:
        dg = None
    if dg is None or float(dg @ Sk @ dg) > 9.0:
        keep = np.arange(prob.n) != k
        sub = _Azb(prob.setup, prob.T[keep], prob.N[keep], prob.X0, prob.Z0)
        gk, _ = sub.solve(g + (dg if dg is not None else 0.0), d[keep], sig)
        return sub.XZ(gk)
    return prob.XZ(g + dg)


# --------------------------------------------------------------------------- solve


@single_threaded_blas
def calibrate_handeye(
    stations: Sequence[Station],
    *,
    setup: str,
    method: str | None = None,
    reject_outliers: bool = True,
    verify: bool = True,
    corners: dict[str, BoardCorners] | None = None,
    camera: Any = None,
    max_residual: tuple[float, float] | None = PLAUSIBLE_RESIDUAL,
    matched_by: str = "id",
) -> HandEyeResult:
    """Solve hand-eye for ``stations``; see the module docstring.

    ``method`` defaults to ``refine`` (reprojection of every board corner) when
    ``corners`` and ``camera`` are given, else ``azb``.

    ``max_residual`` (mm, deg; None to accept anything) bounds the RMS pose residual: a
    robot and a camera that are calibrated at all agree to millimetres, so a residual
    beyond it is a convention or unit error. It is checked first with a fast closed-form
    solve, and the likely mistakes (quaternion order, inverted poses, the other setup)
    are tried so the error can say which one fits. ``matched_by`` (``id`` or ``order``)
    says how the stations were paired, for that message.

    Raises
    ------
    DegenerateError
        Fewer than 3 stations, pure translation, all rotations about one axis.
    InputError
        Unknown setup or method, non-rigid poses, duplicate ids.
    """
    if method is None:
        method = "refine" if corners is not None and camera is not None else "azb"
    if method not in METHODS:
        raise InputError(f"unknown hand-eye method {method!r}; use one of {', '.join(METHODS)}")
    if method == "refine" and (corners is None or camera is None):
        raise InputError("method refine needs the board corners and the camera (image input)")
    use, excluded, diag = _screen_stations(setup, stations, reject_outliers=reject_outliers)
    if max_residual is not None:
        check_plausible(
            setup, stations, _quick_residual(setup, use), max_residual, matched_by=matched_by
        )
    if method == "refine":
        assert corners is not None
        X0, Z0, info0 = _solve(setup, use, "azb")
        X, Z, info = refine_reprojection(setup, use, corners, camera, X0, Z0)
    else:
        X, Z, info = _solve(setup, use, method)
    M, N = _MN(setup, use)
    er, et = _pose_residuals(M, N, X, Z)
    res_mm, res_deg = 1000 * np.linalg.norm(et, axis=1), np.degrees(np.linalg.norm(er, axis=1))
    std_t, std_r = _std_of_X(X, info.get("covariance"))
    loo_method, loo_info = ("azb", info0) if method == "refine" else (method, info)
    verification, loo_X = (
        _leave_one_out(setup, use, loo_method, X, Z, loo_info)
        if verify and len(use) >= 4
        else (None, [])
    )
    std_source, (vt, vr) = "covariance", (std_t, std_r)
    jt, jr = _jackknife_std(X, loo_X)
    if std_t is None and jt is not None:
        std_source, std_t, std_r, vt, vr = "jackknife", jt, jr, jt, jr
    elif std_t is not None and jt is not None:
        assert std_r is not None
        vt, vr = _validated(std_t, jt, len(loo_X)), _validated(std_r, jr, len(loo_X))
    elif std_t is None:
        std_source = "none"
    rms_mm, rms_deg = float(np.sqrt(np.mean(res_mm**2))), float(np.sqrt(np.mean(res_deg**2)))
    if max_residual is not None:
        check_plausible(setup, stations, (rms_mm, rms_deg), max_residual, matched_by=matched_by)
    warnings = list(diag.warnings)
    if excluded:
        ids = [e.id for e in excluded]
        shown = ", ".join(ids[:8]) + (f", … ({len(ids) - 8} more)" if len(ids) > 8 else "")
        warnings.append(f"{len(excluded)} station(s) excluded as inconsistent: {shown}")
    xn, zn = handeye_frame_names(setup)
    return HandEyeResult(
        setup=setup,
        method=method,
        camera_pose=_framed(xn, X),
        target_pose=_framed(zn, Z),
        station_ids=tuple(s.id for s in use),
        excluded=tuple(excluded),
        residuals=tuple(
            StationResidual(s.id, float(a), float(b))
            for s, a, b in zip(use, res_mm, res_deg, strict=True)
        ),
        rms_translation_mm=rms_mm,
        rms_rotation_deg=rms_deg,
        std_translation_mm=std_t,
        std_rotation_deg=std_r,
        std_source=std_source,
        std_validated_translation_mm=vt,
        std_validated_rotation_deg=vr,
        verification=verification,
        diagnostics=diag,
        warnings=tuple(warnings),
        noise={k: float(v) for k, v in info.items() if k.startswith("sigma") or k == "rms_px"},
    )


# --------------------------------------------------------------------------- plausibility


def check_pose_scale(T: np.ndarray, what: str, source: str) -> None:
    """Refuse poses whose median translation no robot cell has (unit errors: millimetres
    in metre columns, or metres in millimetre columns)."""
    if len(T) == 0:
        return
    d = float(np.median(np.linalg.norm(np.asarray(T)[:, :3, 3], axis=1)))
    lo, hi = POSE_RANGE_M
    if d > hi:
        raise InputError(
            f"{source}: {what} lie a median {d:.4g} m away, beyond any robot cell ({hi:g} m): "
            "the translations look like millimetres; label the columns x_mm,y_mm,z_mm or convert to metres"
        )
    if d < lo:
        raise InputError(
            f"{source}: {what} lie a median {d * 1000:.3g} mm away, closer than any robot cell "
            f"({lo * 1000:g} mm): the translations look like metres in millimetre columns"
        )


def _quick_residual(setup: str, stations: Sequence[Station]) -> tuple[float, float]:
    """RMS pose residual (mm, deg) of the closed-form least-squares solution."""
    X, Z, _ = _solve(setup, stations, "lsq")
    M, N = _MN(setup, stations)
    er, et = _pose_residuals(M, N, X, Z)
    mm = 1000 * np.linalg.norm(et, axis=1)
    deg = np.degrees(np.linalg.norm(er, axis=1))
    return float(np.sqrt(np.mean(mm**2))), float(np.sqrt(np.mean(deg**2)))


def _wxyz(T: np.ndarray) -> np.ndarray:
    """``T`` whose rotation was read from quaternion columns holding w, x, y, z."""
    from calibkit.geometry import matrix_from_quat_xyzw

    q = quat_xyzw_from_matrix(T[:3, :3])  # the [x, y, z, w] as read: really [w, x, y, z]
    return make_transform(matrix_from_quat_xyzw([q[1], q[2], q[3], q[0]]), T[:3, 3])


def _alternatives(setup: str) -> list[tuple[str, str, Callable[[Station], Station]]]:
    other = "eye-to-hand" if setup == "eye-in-hand" else "eye-in-hand"
    return [
        ("the robot quaternions are in w, x, y, z order (calibkit reads x, y, z, w)", setup,
         lambda s: Station(s.id, _wxyz(s.T_base_ee), s.T_cam_target)),
        ("the board quaternions are in w, x, y, z order (calibkit reads x, y, z, w)", setup,
         lambda s: Station(s.id, s.T_base_ee, _wxyz(s.T_cam_target))),
        ("the robot poses are inverted (T_ee_base given for T_base_ee)", setup,
         lambda s: Station(s.id, invert_transform(s.T_base_ee), s.T_cam_target)),
        ("the board poses are inverted (T_target_cam given for T_cam_target)", setup,
         lambda s: Station(s.id, s.T_base_ee, invert_transform(s.T_cam_target))),
        (f"the setup is {other}, not {setup}", other, lambda s: s),
    ]  # fmt: skip


def check_plausible(
    setup: str,
    stations: Sequence[Station],
    residual: tuple[float, float],
    limits: tuple[float, float] = PLAUSIBLE_RESIDUAL,
    *,
    matched_by: str = "id",
) -> None:
    """Raise :class:`InputError` when the RMS ``residual`` (mm, deg) exceeds ``limits``,
    naming the convention mistake that fits the stations (if one does)."""
    mm, deg = residual
    if mm <= limits[0] and deg <= limits[1]:
        return
    fits: list[tuple[float, str, float, float]] = []
    for why, s_setup, fix in _alternatives(setup):
        try:
            alt = [fix(s) for s in stations]
            use, _, _ = _screen_stations(s_setup, alt, reject_outliers=len(alt) >= 6)
            a_mm, a_deg = _quick_residual(s_setup, use)
        except (DegenerateError, InputError, np.linalg.LinAlgError, ValueError):
            continue
        if a_mm <= limits[0] and a_deg <= limits[1]:
            fits.append((a_mm / limits[0] + a_deg / limits[1], why, a_mm, a_deg))
    head = (
        f"hand-eye residual {mm:.1f} mm / {deg:.2f} deg RMS is implausible for a calibrated robot "
        f"and camera (limit {limits[0]:g} mm / {limits[1]:g} deg)"
    )
    if fits:
        _, why, a_mm, a_deg = min(fits)
        # Inverting every robot pose is the other setup's equation: say both when both fit.
        whys = {w for _, w, _, _ in fits}
        inv = next((w for w in whys if w.startswith("the robot poses are inverted")), None)
        other = next((w for w in whys if w.startswith("the setup is")), None)
        if inv and other and why in (inv, other):
            why = f"{other}, or {inv} (the same equations)"
        raise InputError(
            f"{head}: {why} — read so, the stations fit to {a_mm:.2f} mm / {a_deg:.3f} deg"
        )
    order = (
        "; the stations were paired by row order (no id column): if the two files list them in "
        "different orders, add an id column to both"
        if matched_by == "order"
        else ""
    )
    raise InputError(
        f"{head}; no common mistake fits (quaternion order, inverted poses, the other setup){order}. "
        "Check that each robot pose and board pose were recorded at the same station, in metres"
    )


def verify_handeye(
    setup: str,
    X: np.ndarray,
    stations: Sequence[Station],
    *,
    Z: np.ndarray | None = None,
    point: np.ndarray | None = None,
    max_rms_mm: float | None = None,
    max_rms_deg: float | None = None,
) -> HandEyeCheck:
    """Check a fixed hand-eye result ``X`` on new stations: each station's board pose
    through the chain (``T_base_ee · X · T_cam_target`` eye-in-hand, ``T_ee_base · X ·
    T_cam_target`` eye-to-hand) against ``Z`` (the board has not moved since calibration)
    or, without ``Z``, against the mean of the other stations (leave-one-out: the spread
    alone measures X). Position errors are taken at ``point`` (board frame, m; default
    the board origin), along the fixed frame's axes."""
    from calibkit.results import HandEyeCheck, StationError

    if len(stations) < (1 if Z is not None else 3):
        raise DegenerateError(
            f"verification needs {'a station' if Z is not None else 'at least 3 stations (2 to compare each one with)'}, got {len(stations)}"
        )
    M, N = _MN(setup, stations)
    Zs = M @ X @ N  # the board pose each station sees
    p = np.zeros(3) if point is None else np.asarray(point, float)
    out = []
    for k, s in enumerate(stations):
        ref = Z if Z is not None else average_transforms(np.delete(Zs, k, axis=0))
        E = invert_transform(ref) @ Zs[k]
        d = ref[:3, :3] @ (E[:3, :3] @ p + E[:3, 3] - p)  # the point's displacement, fixed frame
        dx, dy, dz = (float(v) for v in 1000 * d)
        out.append(StationError(s.id, (dx, dy, dz), float(1000 * np.linalg.norm(d)),
                                float(np.degrees(rotation_angle(E[:3, :3])))))  # fmt: skip
    mm = np.array([e.position_mm for e in out])
    deg = np.array([e.rotation_deg for e in out])
    limits = {
        k: float(v) for k, v in (("rms_mm", max_rms_mm), ("rms_deg", max_rms_deg)) if v is not None
    }
    rms_mm, rms_deg = float(np.sqrt(np.mean(mm**2))), float(np.sqrt(np.mean(deg**2)))
    passed = (
        None
        if not limits
        else rms_mm <= limits.get("rms_mm", np.inf) and rms_deg <= limits.get("rms_deg", np.inf)
    )
    return HandEyeCheck(
        setup=setup,
        reference="result" if Z is not None else "others",
        point="board origin" if point is None else "board centre",
        stations=tuple(out),
        rms_mm=rms_mm,
        rms_deg=rms_deg,
        position_mm=Spread(float(mm.mean()), float(np.median(mm)), float(mm.max())),
        rotation_deg=Spread(float(deg.mean()), float(np.median(deg)), float(deg.max())),
        limits=limits,
        passed=passed,
    )


def _framed(name: str, T: np.ndarray) -> FramedTransform:
    """``T_<parent>_<child>`` named by ``name``."""
    parent, child = name[2:].split("_", 1)
    return FramedTransform(parent, child, T)


def _screen_stations(
    setup: str, stations: Sequence[Station], *, reject_outliers: bool
) -> tuple[list[Station], list[ExcludedStation], MotionDiagnostics]:
    """Validate the stations, diagnose their motions and remove those whose motions
    contradict the others (screw-invariant consensus, from 6 stations on)."""
    ids = [s.id for s in stations]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise InputError(f"duplicate station ids: {', '.join(dup)}")
    for s in stations:
        check_transform(s.T_base_ee, source=f"station {s.id}: T_base_ee")
        check_transform(s.T_cam_target, source=f"station {s.id}: T_cam_target")
    diag = diagnose_motions(setup, stations)
    if not (reject_outliers and len(stations) >= 6):
        return list(stations), [], diag
    removed, med = consensus_outliers(setup, stations)
    excluded = [
        ExcludedStation(
            stations[r].id,
            "motions inconsistent with the other stations (screw-invariant consensus)",
            float(med["angle_deg"][r]),
            float(med["pitch_mm"][r]),
        )
        for r in removed
    ]
    use_idx = [k for k in range(len(stations)) if k not in removed]
    if len(use_idx) >= 10:  # enough redundancy for a residual consensus (8 real ViSP stations: not)
        rest = [stations[k] for k in use_idx]
        more, score, (sig_t, sig_r) = residual_outliers(setup, rest)
        for k in more:
            excluded.append(
                ExcludedStation(
                    rest[k].id,
                    f"pose residual {score[k]:.1f} σ from a consensus solution of the others "
                    f"(noise σ {sig_t:.2f} mm, {sig_r:.3f}° per axis)",
                    float(med["angle_deg"][use_idx[k]]),
                    float(med["pitch_mm"][use_idx[k]]),
                )
            )
        use_idx = [use_idx[k] for k in range(len(rest)) if k not in more]
    use = [stations[k] for k in use_idx]
    return use, excluded, diagnose_motions(setup, use) if excluded else diag


def _pose_deltas(T0: np.ndarray, Ts: np.ndarray) -> np.ndarray:
    """(n, 6): translation difference (mm, along the parent axes) and rotation (deg, about
    T0's own axes) of each of ``Ts`` (n, 4, 4) from ``T0``."""
    Ts = np.asarray(Ts, float).reshape(-1, 4, 4)
    dr = np.degrees(rotvec_from_matrix(np.einsum("ji,njk->nik", T0[:3, :3], Ts[:, :3, :3])))
    return np.concatenate([1000 * (Ts[:, :3, 3] - T0[:3, 3]), dr], axis=1)


def _jackknife_sigma(deltas: np.ndarray) -> np.ndarray:
    """Per column of ``deltas`` (k, m), the jackknife σ sqrt((k − 1)/k Σ (θ_i − θ̄)²)."""
    k = len(deltas)
    return np.sqrt((k - 1) / k * ((deltas - deltas.mean(axis=0)) ** 2).sum(axis=0))


def _jackknife_std(
    X: np.ndarray, loo_X: Sequence[np.ndarray]
) -> tuple[tuple[float, ...] | None, tuple[float, ...] | None]:
    """Jackknife 1σ of X from its leave-one-out solutions: translation (mm, parent axes),
    rotation (deg, about X's own axes)."""
    if len(loo_X) < 4:
        return None, None
    sig = _jackknife_sigma(_pose_deltas(X, np.asarray(loo_X)))
    return tuple(float(v) for v in sig[:3]), tuple(float(v) for v in sig[3:])


def _validated(
    formal: tuple[float, ...], jack: tuple[float, ...] | None, n: int
) -> tuple[float, ...]:
    """Per component: the jackknife σ where it exceeds the formal one significantly (its
    variance ratio beyond the 95 % quantile of χ²_{n−1}/(n−1), Wilson–Hilferty), else the
    formal σ. Real data carries systematic error the covariance does not see."""
    if jack is None or n < 4:
        return formal
    k = n - 1
    q = (1 - 2 / (9 * k) + 1.6449 * np.sqrt(2 / (9 * k))) ** 3  # χ²_k 95 % / k
    return tuple(
        float(j) if f > 0 and (j / f) ** 2 > q else float(f)
        for f, j in zip(formal, jack, strict=True)
    )


def _std_of_X(
    X: np.ndarray, cov: np.ndarray | None
) -> tuple[tuple[float, ...] | None, tuple[float, ...] | None]:
    """1σ of X's translation (mm, along the parent frame's axes) and rotation (deg, about
    X's own axes) from the covariance of the local parameters ``X = X0 · [R(δr) | δt]``."""
    if cov is None or not np.all(np.isfinite(cov)):
        return None, None
    R0 = X[:3, :3]
    std_r = tuple(float(v) for v in np.degrees(np.sqrt(np.diag(cov)[0:3])))
    std_t = tuple(float(v) for v in 1000 * np.sqrt(np.diag(R0 @ cov[3:6, 3:6] @ R0.T)))
    return std_t, std_r


def _solve(
    setup: str, stations: Sequence[Station], method: str
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    M, N = _MN(setup, stations)
    i, j = _pairs(len(stations))
    A, B = _AB(M, N, i, j)
    ang = rotation_angle(A[:, :3, :3])
    good = (ang > np.radians(2)) & (ang < np.radians(170))
    if good.sum() >= 2:
        A, B = A[good], B[good]
    info: dict[str, Any] = {}
    if method in OPENCV_METHODS:
        X = _opencv(setup, stations, method)
    elif method == "tsai":
        X = _tsai_lenz(A, B)
    elif method == "lsq":
        X = _refine_axxb(A, B, _lsq_closed(A, B))
    else:  # azb
        X0 = _refine_axxb(A, B, _lsq_closed(A, B))
        T_be = np.array([s.T_base_ee for s in stations])
        X, Z, info = _refine_azb(setup, T_be, N, X0, _Z_from_X(M, N, X0))
        return X, Z, info
    return X, _Z_from_X(M, N, X), info


def _leave_one_out(
    setup: str,
    stations: Sequence[Station],
    method: str,
    X: np.ndarray,
    Z: np.ndarray,
    info: dict[str, Any],
) -> tuple[Verification | None, list[np.ndarray]]:
    """Hold each station out, solve on the rest, predict its board pose through the chain.
    Returns the verification and the held-out solutions X_k (for the jackknife σ).

    For ``azb`` each held-out solution is a linearised update of the full one
    (:func:`_azb_left_out`: one Newton step on the reduced system, refitted where the
    station moves the solution by more than 3σ) — the cost of one solve, not n."""
    out = []
    sols: list[np.ndarray] = []
    for k, s in enumerate(stations):
        rest = [t for m, t in enumerate(stations) if m != k]
        try:
            if method == "azb" and "_azb" in info:
                Xk, Zk = _azb_left_out(info, k)
            else:
                Xk, Zk, _ = _solve(setup, rest, method)
        except (DegenerateError, np.linalg.LinAlgError):
            continue
        M, _ = _MN(setup, [s])
        N_pred = invert_transform(Xk) @ invert_transform(M[0]) @ Zk
        mm, deg = transform_distance(N_pred, s.T_cam_target)
        out.append(StationCheck(s.id, float(mm), float(deg)))
        sols.append(Xk)
    if not out:
        return None, []
    p = np.array([o.position_mm for o in out])
    r = np.array([o.rotation_deg for o in out])
    M, N = _MN(setup, stations)
    Zi = M @ X @ N
    zmm, zdeg = transform_distance(Zi, Z[None])
    return Verification(
        method="leave-one-out: board pose predicted through the chain vs measured",
        stations=tuple(out),
        position_mm=Spread(float(p.mean()), float(np.median(p)), float(p.max())),
        rotation_deg=Spread(float(r.mean()), float(np.median(r)), float(r.max())),
        fixed_transform_spread=FixedTransformSpread(
            float(np.sqrt(np.mean(zmm**2))), float(np.sqrt(np.mean(zdeg**2)))
        ),
    ), sols


# --------------------------------------------------------------------------- reprojection refinement


def _reprojection(
    setup: str,
    x: np.ndarray,
    st: np.ndarray,
    Tbe: np.ndarray,
    X0: np.ndarray,
    Z0: np.ndarray,
    P: np.ndarray,
    kk: np.ndarray,
    *,
    jacobian: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Pixels (m, 2) of board corners ``P`` (m, 3), corner j seen at station ``st[j]``,
    through an ideal pinhole ``kk`` (fx, fy, cx, cy). ``x`` = [X and Z as S(·) of X0, Z0
    (12), each station's robot-pose correction (6 n)] with S(ω, v) = [R(ω) | v]; ``Tbe``
    (n, 4, 4) the measured robot poses, corrected as Tbe·S(d_i). The board pose is
    N = X⁻¹ · T_ee_base · Z (eye-in-hand) or X⁻¹ · T_base_ee · Z (eye-to-hand).

    With ``jacobian`` also d pixel / d (x's 12 globals, the corner's station's 6) (m, 2,
    18), in closed form (the tests hold it equal to casadi's automatic derivatives). Every
    rotation is built once (globals) or once per station, then gathered per corner."""
    from calibkit._projection import left_jacobian

    n = len(Tbe)
    wx, vx, wz, vz = x[0:3], x[3:6], x[6:9], x[9:12]
    d = x[12:].reshape(n, 6)
    wd, vd = d[:, :3], d[:, 3:]
    Rwx, Rwz = matrix_from_rotvec(wx), matrix_from_rotvec(wz)
    Rwd = matrix_from_rotvec(wd)
    Rb, tb = Tbe[:, :3, :3], Tbe[:, :3, 3]
    Rx, tx = X0[:3, :3] @ Rwx, X0[:3, :3] @ vx + X0[:3, 3]
    Rz, tz = Z0[:3, :3] @ Rwz, Z0[:3, :3] @ vz + Z0[:3, 3]
    Rm, tm = Rb @ Rwd, np.einsum("nij,nj->ni", Rb, vd) + tb  # true robot poses
    if setup == "eye-in-hand":  # A = Tm⁻¹
        RA = np.swapaxes(Rm, 1, 2)
        tA = -np.einsum("nij,nj->ni", RA, tm)
    else:  # A = Tm
        RA, tA = Rm, tm
    # c = Rxᵀ (RA (Rz P + tz) + tA − tx) = C_i P + c_i per station
    C = Rx.T @ RA @ Rz
    cv = np.einsum("ij,nj->ni", Rx.T, np.einsum("nij,j->ni", RA, tz) + tA - tx)
    c = np.einsum("mij,mj->mi", C[st], P) + cv[st]
    fx, fy, cx, cy = kk
    iz = 1.0 / c[:, 2]
    uv = np.stack([fx * c[:, 0] * iz + cx, fy * c[:, 1] * iz + cy], axis=1)
    if not jacobian:
        return uv, None
    m = len(P)
    dc = np.empty((m, 3, 18))
    # X = X0 S(px): c = R(ωx)ᵀ w, w = R(ωx) c  ->  dc/dωx = [c]× R(ωx)ᵀ J_l(ωx)
    dc[:, :, 0:3] = skew(c) @ (Rwx.T @ left_jacobian(wx[None])[0])
    dc[:, :, 3:6] = -Rwx.T
    # Z = Z0 S(pz): d(S(pz) P) = −R(ωz)[P]× J_r(ωz) dωz + dvz, then through Rxᵀ RA Rz0
    RcZ = Rx.T @ RA @ Z0[:3, :3]  # (n, 3, 3)
    dc[:, :, 6:9] = -(RcZ @ Rwz)[st] @ skew(P) @ left_jacobian(-wz[None])[0]
    dc[:, :, 9:12] = RcZ[st]
    q = np.einsum("ij,mj->mi", Rz, P) + tz  # Z P
    if setup == "eye-in-hand":
        # A q = R(ωd)ᵀ (Rbᵀ (q − tb) − vd) = R(ωd)ᵀ w_d: d/dωd = [A q]× R(ωd)ᵀ J_l(ωd)
        aq = np.einsum("mij,mj->mi", RA[st], q) + tA[st]
        Rwdt = np.swapaxes(Rwd, 1, 2)
        dc[:, :, 12:15] = Rx.T @ skew(aq) @ (Rwdt @ left_jacobian(wd))[st]
        dc[:, :, 15:18] = (-Rx.T @ Rwdt)[st]
    else:
        # A q = Rb (R(ωd) q + vd) + tb: d/dωd = −Rb R(ωd) [q]× J_r(ωd)
        dc[:, :, 12:15] = -(Rx.T @ Rm)[st] @ skew(q) @ left_jacobian(-wd)[st]
        dc[:, :, 15:18] = (Rx.T @ Rb)[st]
    duv = np.zeros((m, 2, 3))
    duv[:, 0, 0] = fx * iz
    duv[:, 0, 2] = -fx * c[:, 0] * iz**2
    duv[:, 1, 1] = fy * iz
    duv[:, 1, 2] = -fy * c[:, 1] * iz**2
    return uv, duv @ dc


def refine_reprojection(
    setup: str,
    stations: Sequence[Station],
    corners: dict[str, BoardCorners],
    camera: Any,
    X0: np.ndarray,
    Z0: np.ndarray,
    *,
    max_rounds: int = 8,
    sigma0: tuple[float, float, float] = (0.3, np.radians(0.02), 0.2e-3),
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Minimise the reprojection error of every board corner over X, Z and a small
    correction of each robot pose (weighted prior), with closed-form Jacobians.

    The corner noise (px) and the robot-pose noise (rotation, translation) are
    variance components re-estimated from the residuals (residual sum of squares over
    each group's redundancy), so neither has to be assumed.
    """
    n = len(stations)
    und = []
    for s in stations:
        c = corners[s.id]
        u = camera.undistort_points(c.image_points)
        ok = np.isfinite(u).all(axis=1)
        und.append((c.object_points[ok], u[ok]))
    st_idx = np.concatenate([np.full(len(o), i) for i, (o, _) in enumerate(und)])
    obj = np.concatenate([o for o, _ in und])
    obs = np.concatenate([u for _, u in und])
    m = len(obj)
    order = np.argsort(st_idx, kind="stable")  # corners grouped by station (already are)
    assert np.all(order == np.arange(m))
    bounds = np.concatenate([[0], np.cumsum(np.bincount(st_idx, minlength=n))])
    Tbe = np.array([s.T_base_ee for s in stations])
    kk = np.array([camera.fx, camera.fy, camera.cx, camera.cy])
    s_px, s_r, s_t = sigma0
    x = np.zeros(12 + 6 * n)
    Xc, Zc = X0.copy(), Z0.copy()

    def residual(x: np.ndarray) -> np.ndarray:
        return _reprojection(setup, x, st_idx, Tbe, Xc, Zc, obj, kk, jacobian=False)[0] - obs

    def cost(r: np.ndarray, x: np.ndarray, s: np.ndarray) -> float:
        d = x[12:].reshape(n, 6)
        return float(
            np.sum(r**2) / s[0] ** 2
            + np.sum(d[:, :3] ** 2) / s[1] ** 2
            + np.sum(d[:, 3:] ** 2) / s[2] ** 2
        )

    def normal(
        x: np.ndarray, s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Residuals (m, 2), whitened per-corner Jacobians (m, 2, 18), JᵀJ and Jᵀr (block-built)."""
        uv, Jp = _reprojection(setup, x, st_idx, Tbe, Xc, Zc, obj, kk, jacobian=True)
        assert Jp is not None
        r = uv - obs
        J = Jp / s[0]
        rw = r / s[0]
        N = 12 + 6 * n
        A = np.zeros((N, N))
        g = np.zeros(N)
        d = x[12:].reshape(n, 6)
        pw = np.array([1 / s[1] ** 2] * 3 + [1 / s[2] ** 2] * 3)
        # corners are grouped by station: one (2 m_i x 18) block product per station
        for i in range(n):
            Ji = J[bounds[i] : bounds[i + 1]].reshape(-1, 18)
            Hi = Ji.T @ Ji
            gi = Ji.T @ rw[bounds[i] : bounds[i + 1]].reshape(-1)
            c = 12 + 6 * i
            A[:12, :12] += Hi[:12, :12]
            g[:12] += gi[:12]
            A[:12, c : c + 6] = Hi[:12, 12:]
            A[c : c + 6, :12] = Hi[12:, :12]
            A[c : c + 6, c : c + 6] = Hi[12:, 12:] + np.diag(pw)
            g[c : c + 6] = gi[12:] + pw * d[i]
        return r, J, A, g

    info: dict[str, Any] = {}
    sig = np.array([s_px, s_r, s_t])
    for _round in range(max_rounds):
        lam = 1e-3
        r = residual(x)
        c = cost(r, x, sig)
        gain = np.inf
        for _it in range(50):
            _, _, A, g = normal(x, sig)
            improved = False
            for _ in range(10):
                step = -np.linalg.solve(A + lam * np.diag(np.maximum(np.diag(A), 1e-12)), g)
                rn = residual(x + step)
                cn = cost(rn, x + step, sig)
                if cn <= c:
                    gain = c - cn  # in χ² units: the cost is whitened
                    x, r, c = x + step, rn, cn
                    lam = max(lam / 3, 1e-12)
                    improved = True
                    break
                lam *= 5
            # converged when the step gained < 1e-3 χ²: the solution moved < 0.03σ
            if not improved or gain < 1e-3:
                break
        # Variance components: group SSR over redundancy, with h_ii from the 18 columns each corner touches.
        r, J, A, _ = normal(x, sig)
        try:
            Ainv = np.linalg.inv(A)
        except np.linalg.LinAlgError:
            break
        h_px = 0.0
        for i in range(n):
            cols = np.r_[0:12, 12 + 6 * i : 18 + 6 * i]
            Si = Ainv[np.ix_(cols, cols)]
            Ji = J[bounds[i] : bounds[i + 1]].reshape(-1, 18)
            h_px += float(np.sum((Ji @ Si) * Ji))
        d = x[12:].reshape(n, 6)
        pdiag = np.diag(Ainv)[12:].reshape(n, 6)
        h_r = float(np.sum(pdiag[:, :3]) / sig[1] ** 2)
        h_t = float(np.sum(pdiag[:, 3:]) / sig[2] ** 2)
        red = np.array([2 * m - h_px, 3 * n - h_r, 3 * n - h_t])
        ssr = np.array([np.sum(r**2), np.sum(d[:, :3] ** 2), np.sum(d[:, 3:] ** 2)])
        new = sig.copy()
        ok = red > 0.5
        new[ok] = np.sqrt(ssr[ok] / red[ok])
        new = np.maximum(new, [1e-4, np.radians(1e-5), 1e-7])
        done = np.all(np.abs(new / sig - 1) < 0.03)
        sig = new
        info = {
            "covariance": Ainv[:12, :12],
            "sigma_corner_px": float(sig[0]),
            "sigma_robot_rot_deg": float(np.degrees(sig[1])),
            "sigma_robot_trans_mm": float(1000 * sig[2]),
        }
        if done:
            break
    X = Xc @ _small(x[0:6])
    Z = Zc @ _small(x[6:12])
    # Re-express the covariance for the final state (the perturbations were about X0, Z0).
    info["rms_px"] = float(np.sqrt(np.mean(np.sum(residual(x) ** 2, axis=1))))
    return X, Z, info
