"""Hand-eye ground truth: stations with known X and Z and chosen noise, as poses or as
projected board corners."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.camera import CameraModel
from calibkit.errors import InputError
from calibkit.geometry import make_transform, matrix_from_rotvec, transform_points
from calibkit.targets import TargetSpec

# --------------------------------------------------------------------------- hand-eye


#: Noise regimes of ``calibkit synth handeye`` (1σ per axis: rotation deg, translation mm).
HANDEYE_REGIMES: dict[str, dict[str, tuple[float, float]]] = {
    # A precise arm; the board pose from the image is the noisy part.
    "camera-noise": {"robot": (0.005, 0.05), "camera": (0.15, 0.8)},
    # A compliant or poorly calibrated arm; the board pose is good.
    "robot-noise": {"robot": (0.1, 1.0), "camera": (0.02, 0.1)},
}


def perturb_pose(
    T: np.ndarray, rng: np.random.Generator, rot_deg: float, trans_mm: float
) -> np.ndarray:
    """Right-multiply by a random small motion: rotation ~ N(0, rot_deg²) per axis, translation ~ N(0, trans_mm²)."""
    d = make_transform(
        matrix_from_rotvec(np.radians(rot_deg) * rng.normal(size=3)),
        1e-3 * trans_mm * rng.normal(size=3),
    )
    return T @ d


def default_handeye_XZ(setup: str) -> tuple[np.ndarray, np.ndarray]:
    """The X and Z of the synthetic stations: eye-in-hand a camera 8 cm off the flange and
    a board on the table; eye-to-hand a camera 1.1 m from the base and a board on the flange."""
    if setup == "eye-in-hand":
        return (
            make_transform(matrix_from_rotvec([0.02, -0.03, np.pi / 2]), [0.045, -0.032, 0.061]),
            make_transform(matrix_from_rotvec([np.pi, 0.0, 0.3]), [0.55, 0.05, 0.02]),
        )
    return (
        make_transform(matrix_from_rotvec([-1.1, -1.1, 1.3]), [0.95, -0.05, 0.48]),
        make_transform(matrix_from_rotvec([0.1, -0.05, 0.4]), [0.01, -0.02, 0.06]),
    )


def synth_handeye_stations(
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    *,
    robot_noise: tuple[float, float] = (0.0, 0.0),
    camera_noise: tuple[float, float] = (0.0, 0.0),
    X: np.ndarray | None = None,
    Z: np.ndarray | None = None,
    distance_m: tuple[float, float] = (0.35, 0.7),
    tilt_deg: tuple[float, float] = (5.0, 40.0),
) -> tuple[list[Any], dict[str, Any]]:
    """Stations with known X and Z and chosen noise (1σ per axis: (deg, mm)).

    eye-in-hand: the board lies on the table (``Z = T_base_target``), the camera on the
    flange looks at it from random viewpoints. eye-to-hand: the camera is fixed
    (``X = T_base_cam``), the board on the flange is shown to it in random poses.
    Robot noise perturbs ``T_base_ee``, camera noise ``T_cam_target``.
    """
    from calibkit.handeye import Station

    X0, Z0 = default_handeye_XZ(setup)
    X = X0 if X is None else X
    Z = Z0 if Z is None else Z
    stations, truth_poses = [], []
    for k in range(n_stations):
        axis = rng.normal(size=2)
        axis = np.array([*axis / np.linalg.norm(axis), 0.0])
        R = matrix_from_rotvec(axis * np.radians(rng.uniform(*tilt_deg))) @ matrix_from_rotvec(
            [0, 0, rng.uniform(-np.pi, np.pi)]
        )
        t = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.06, 0.06), rng.uniform(*distance_m)])
        T_cam_target = make_transform(R, t)
        if setup == "eye-in-hand":
            T_base_ee = Z @ np.linalg.inv(T_cam_target) @ np.linalg.inv(X)
        else:
            T_base_ee = X @ T_cam_target @ np.linalg.inv(Z)
        truth_poses.append((T_base_ee, T_cam_target))
        stations.append(
            Station(
                id=f"st{k:02d}",
                T_base_ee=perturb_pose(T_base_ee, rng, *robot_noise),
                T_cam_target=perturb_pose(T_cam_target, rng, *camera_noise),
            )
        )
    truth = {
        "setup": setup,
        "X": X,
        "Z": Z,
        "robot_noise_deg_mm": robot_noise,
        "camera_noise_deg_mm": camera_noise,
        "true_poses": truth_poses,
    }
    return stations, truth


def synth_handeye_corners(
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    camera: CameraModel,
    spec: TargetSpec,
    *,
    robot_noise: tuple[float, float] = (0.0, 0.0),
    pixel_noise: float = 0.0,
) -> tuple[list[Any], dict[str, Any], dict[str, Any]]:
    """Image-level hand-eye data: true board poses projected through ``camera`` with
    Gaussian corner noise (px); board poses for the pose-based solvers come from PnP on
    those noisy corners, as they would from images. Returns (stations, corners, truth)."""
    from calibkit.camera import solve_board_pose
    from calibkit.handeye import BoardCorners, Station

    st, truth = synth_handeye_stations(setup, n_stations, rng, robot_noise=robot_noise)
    P = spec.object_points()
    # Re-centre the board so that its centre is where synth_handeye_stations put the target origin.
    centre = P.mean(axis=0)
    P = P - centre
    stations, corners = [], {}
    for s, (_, T_ct) in zip(st, truth["true_poses"], strict=True):
        uv = camera.project(transform_points(T_ct, P))
        uv = uv + rng.normal(0.0, pixel_noise, uv.shape)
        stations.append(Station(s.id, s.T_base_ee, solve_board_pose(camera, P, uv)))
        corners[s.id] = BoardCorners(object_points=P, image_points=uv)
    return stations, corners, truth


def make_handeye_dataset(
    out_dir: str | Path,
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    *,
    regime: str = "camera-noise",
    corrupt: int = 0,
    n_verify: int = 0,
    X: np.ndarray | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``robot_poses.csv`` (``T_base_ee``), ``target_poses.csv`` (``T_cam_target``)
    and ``truth.yaml`` (the true X and Z, the noise, the corrupted stations). ``X``: the
    camera mount to use (``T_ee_cam`` / ``T_base_cam``; default calibkit's fixed one). ``corrupt``
    stations get a robot pose off by 5° / 20 mm (a wrong joint log). ``n_verify`` more
    stations with the same X, Z and noise (never corrupted) go to ``verify/`` (ids
    ``v00``…), for ``calibkit handeye verify``. Returns the truth."""
    from calibkit.io import PoseTable, write_poses_csv, write_yaml
    from calibkit.io import provenance as made
    from calibkit.results import handeye_frame_names

    if regime not in (*HANDEYE_REGIMES, "none"):
        raise InputError(
            f"unknown noise regime {regime!r}; use {', '.join(HANDEYE_REGIMES)} or none"
        )
    nz = HANDEYE_REGIMES.get(regime, {"robot": (0.0, 0.0), "camera": (0.0, 0.0)})
    st_all, truth = synth_handeye_stations(
        setup, n_stations + n_verify, rng, robot_noise=nz["robot"], camera_noise=nz["camera"], X=X
    )
    st, held = st_all[:n_stations], st_all[n_stations:]
    bad = (
        sorted(rng.choice(n_stations, size=min(corrupt, n_stations), replace=False).tolist())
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
    xn, zn = handeye_frame_names(setup)
    out = Path(out_dir)
    write_poses_csv(out / "robot_poses.csv", PoseTable(T=T_be, ids=ids, name="T_base_ee"))
    write_poses_csv(
        out / "target_poses.csv",
        PoseTable(T=np.array([s.T_cam_target for s in st]), ids=ids, name="T_cam_target"),
    )
    if held:
        vids = tuple(f"v{k:02d}" for k in range(len(held)))
        (out / "verify").mkdir(exist_ok=True)
        write_poses_csv(
            out / "verify" / "robot_poses.csv",
            PoseTable(T=np.array([s.T_base_ee for s in held]), ids=vids, name="T_base_ee"),
        )
        write_poses_csv(
            out / "verify" / "target_poses.csv",
            PoseTable(T=np.array([s.T_cam_target for s in held]), ids=vids, name="T_cam_target"),
        )
    doc = {
        "kind": "synth_handeye",
        **(dict(provenance) if provenance is not None else made()),
        "setup": setup,
        xn: truth["X"],
        zn: truth["Z"],
        "regime": regime,
        "robot_noise_deg_mm": list(nz["robot"]),
        "camera_noise_deg_mm": list(nz["camera"]),
        "corrupted_stations": [ids[k] for k in bad],
        "verify_stations": n_verify,
    }
    write_yaml(out / "truth.yaml", doc)
    return doc


def synth_handeye_streams(
    setup: str,
    rng: np.random.Generator,
    *,
    n_poses: int = 12,
    offset_s: float = 0.0,
    pause_s: float = 1.0,
    move_s: float = 1.5,
    robot_rate_hz: float = 200.0,
    camera_rate_hz: float = 20.0,
    board_noise: tuple[float, float] = (0.05, 0.3),
) -> dict[str, Any]:
    """Time-stamped pose streams of a hand-eye session: the robot visits ``n_poses``
    poses (:func:`synth_handeye_stations`), pausing ``pause_s`` at each and moving
    ``move_s`` between them (slerp with a smoothstep time warp); its stream at
    ``robot_rate_hz`` on its clock, the board's at ``camera_rate_hz`` on the camera clock
    with t_robot = t_camera + ``offset_s``, board-pose noise (deg, mm; 1σ per axis).
    Returns ``t_robot``, ``T_base_ee``, ``t_cam``, ``T_cam_target``, ``X``, ``Z``."""
    from scipy.spatial.transform import Rotation, Slerp

    from calibkit.geometry import invert_transform

    st, truth = synth_handeye_stations(setup, n_poses, rng)
    P = np.array([s.T_base_ee for s in st])
    key_t, key_T = [], []
    t = 0.0
    for k in range(len(P)):
        key_t += [t, t + pause_s]
        key_T += [P[k], P[k]]
        t += pause_s + move_s
    kt, kT = np.array(key_t), np.array(key_T)
    tr = np.arange(0, kt[-1], 1 / robot_rate_hz)
    seg = np.clip(np.searchsorted(kt, tr, side="right") - 1, 0, len(kt) - 2)
    u = (tr - kt[seg]) / (kt[seg + 1] - kt[seg])
    u = u * u * (3 - 2 * u)
    Tr = np.empty((len(tr), 4, 4))
    for k in np.unique(seg):
        m = seg == k
        sl = Slerp([0, 1], Rotation.from_matrix(kT[k : k + 2, :3, :3]))
        Tr[m, :3, :3] = sl(u[m]).as_matrix()
        Tr[m, :3, 3] = (1 - u[m])[:, None] * kT[k, :3, 3] + u[m][:, None] * kT[k + 1, :3, 3]
        Tr[m, 3] = (0, 0, 0, 1)
    tc = np.arange(0.05, kt[-1] - 0.2 - offset_s, 1 / camera_rate_hz)
    Tbe = np.array([Tr[min(round((x + offset_s) * robot_rate_hz), len(tr) - 1)] for x in tc])
    M = Tbe if setup == "eye-in-hand" else invert_transform(Tbe)
    N = invert_transform(truth["X"]) @ invert_transform(M) @ truth["Z"]
    sr, sm = np.radians(board_noise[0]), board_noise[1] / 1000
    for k in range(len(N)):
        N[k] = N[k] @ make_transform(matrix_from_rotvec(rng.normal(0, sr, 3)), rng.normal(0, sm, 3))
    return {
        "t_robot": tr,
        "T_base_ee": Tr,
        "t_cam": tc,
        "T_cam_target": N,
        "X": truth["X"],
        "Z": truth["Z"],
    }


def make_handeye_stream_dataset(
    out_dir: str | Path,
    setup: str,
    rng: np.random.Generator,
    *,
    n_poses: int = 12,
    offset_s: float = 0.0,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``robot.tum`` (T_base_ee, robot clock), ``board.tum`` (T_cam_target, camera
    clock) and ``truth.yaml`` (X, Z, the clock offset) of :func:`synth_handeye_streams`:
    a rehearsal of ``calibkit handeye stream``."""
    from calibkit.io import PoseTable, write_yaml
    from calibkit.io import provenance as made
    from calibkit.pose_io import write_pose_file
    from calibkit.results import handeye_frame_names

    s = synth_handeye_streams(setup, rng, n_poses=n_poses, offset_s=offset_s)
    out = Path(out_dir)
    for name, t, T, what in (("robot.tum", s["t_robot"], s["T_base_ee"], "T_base_ee"),
                             ("board.tum", s["t_cam"], s["T_cam_target"], "T_cam_target")):  # fmt: skip
        write_pose_file(out / name, PoseTable(T, tuple(f"{x:.6f}" for x in t), what), "tum")
    xn, zn = handeye_frame_names(setup)
    doc = {
        "kind": "synth_handeye", **(dict(provenance) if provenance is not None else made()),
        "setup": setup, xn: s["X"], zn: s["Z"], "stream": {
            "clock_offset_s": offset_s, "note": "t_robot = t_camera + clock_offset_s",
            "poses": n_poses, "robot_rate_hz": 200.0, "camera_rate_hz": 20.0,
            "board_noise_deg_mm": [0.05, 0.3],
        },
    }  # fmt: skip
    write_yaml(out / "truth.yaml", doc)
    return doc


# --------------------------------------------------------------------------- rendered stations

#: The default board of ``synth handeye --images``: a ChArUco board detects at any roll
#: and in partial views (the 9x6 checkerboard of ``synth intrinsics`` would do too).
DEFAULT_HANDEYE_TARGET = TargetSpec(
    type="charuco",
    name="charuco_7x5_40mm_30mm_5x5_100",
    squares=(7, 5),
    square_size_m=0.04,
    marker_size_m=0.03,
    dictionary="DICT_5X5_100",
    legacy_pattern=False,
)


def _write_joints(path: Path, ids: Sequence[str], q: np.ndarray, types: Sequence[str]) -> None:
    """A joint log ``id, q1_deg…`` (radians / metres in; degrees, and mm for prismatic
    joints, written)."""
    from calibkit.io import atomic_path, csv_text

    prismatic = np.array([t == "prismatic" for t in types])
    cols = [f"q{i + 1}_{'mm' if p else 'deg'}" for i, p in enumerate(prismatic)]
    scale = np.where(prismatic, 1000.0, 180.0 / np.pi)
    rows = [[i, *(f"{v:.6f}" for v in row * scale)] for i, row in zip(ids, q, strict=True)]
    with atomic_path(path) as tmp:
        tmp.write_text(csv_text(["id", *cols], rows))


def _robot_geometry(
    setup: str, spec: TargetSpec, reach: float
) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """X, Z and a camera distance range that put the stations inside an arm's reach.

    eye-in-hand: the board lies face up on the table in front of the robot, 0.45 reach
    out; the camera on the flange (X as in :func:`synth_handeye_stations`) sees it from
    0.25–0.5 reach. eye-to-hand: the board is mounted face out on the flange; the camera
    stands 0.9 reach out, 0.5 reach up, looking back at the robot's working region."""
    c = spec.centre()
    # The printed face toward +z of the table (eye-in-hand) or of the flange (eye-to-hand):
    # a camera with R_cam_target_frontal looks at it along its own +z, i.e. along −z.
    R = matrix_from_rotvec([np.pi, 0.0, 0.0]) @ spec.R_cam_target_frontal()
    if setup == "eye-in-hand":
        X = make_transform(matrix_from_rotvec([0.02, -0.03, np.pi / 2]), [0.045, -0.032, 0.061])
        Z = make_transform(R, np.array([0.45 * reach, 0.0, 0.0]) - R @ c)
        return X, Z, (0.25 * reach, 0.5 * reach)
    Z = make_transform(R, np.array([0.0, 0.0, 0.012]) - R @ c)
    eye = np.array([0.9 * reach, 0.0, 0.5 * reach])
    look = np.array([0.4 * reach, 0.0, 0.3 * reach])
    z = (look - eye) / np.linalg.norm(look - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    X = make_transform(np.column_stack([x, np.cross(z, x), z]), eye)  # T_base_cam
    return X, Z, (0.35 * reach, 0.6 * reach)


def synth_image_stations(
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    camera: CameraModel,
    spec: TargetSpec,
    *,
    robot: Any = None,
    distance_m: tuple[float, float] | None = None,
    tilt_deg: tuple[float, float] = (10.0, 45.0),
    max_tries: int = 200,
) -> dict[str, Any]:
    """True station geometry for rendered hand-eye images: every board pose shows the
    whole board, seen from its front (a single ArUco marker included: its frame's z
    points out of the marker), in the image of ``camera``.

    With ``robot`` (a :class:`calibkit.kinematics.Robot`) X and Z are placed within its
    reach and every station has joint values (inverse kinematics within the limits).
    Returns ``{"X", "Z", "T_base_ee", "T_cam_target", "joints"}`` (arrays; joints None
    without a robot)."""
    from calibkit.geometry import invert_transform
    from calibkit.synthetic.intrinsics import random_board_pose

    if robot is not None:
        X, Z, rng_d = _robot_geometry(setup, spec, robot.reach_m())  # same X, Z for every seed
        dist = distance_m or rng_d
    else:
        X, Z = default_handeye_XZ(setup)
        dist = distance_m or (0.35, 0.7)
    poses_ee, poses_ct, joints = [], [], []
    q_prev = None
    for _ in range(n_stations):
        for _try in range(max_tries):
            T_ct = random_board_pose(spec, camera, rng, distance_m=dist, tilt_deg=tilt_deg)
            if setup == "eye-in-hand":
                T_be = Z @ invert_transform(T_ct) @ invert_transform(X)
            else:
                T_be = X @ T_ct @ invert_transform(Z)
            if robot is None:
                break
            starts = ([q_prev] if q_prev is not None else []) + list(
                robot.random_configurations(4, rng)
            )
            q = next((s for s in (robot.ik(T_be, q0) for q0 in starts) if s is not None), None)
            if q is not None:
                q_prev = q
                joints.append(q)
                break
        else:
            raise InputError(
                f"could not place {n_stations} stations within the reach of {robot.name} "
                f"(camera {dist[0]:.2f}-{dist[1]:.2f} m from the board); try another --distance-m"
            )
        poses_ee.append(T_be)
        poses_ct.append(T_ct)
    return {
        "X": X,
        "Z": Z,
        "T_base_ee": np.array(poses_ee),
        "T_cam_target": np.array(poses_ct),
        "joints": np.array(joints) if robot is not None else None,
    }


def make_handeye_image_dataset(
    out_dir: str | Path,
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    *,
    camera: CameraModel,
    spec: TargetSpec,
    robot: Any = None,
    regime: str = "camera-noise",
    corrupt: int = 0,
    distance_m: tuple[float, float] | None = None,
    n_verify: int = 0,
    provenance: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A hand-eye rehearsal from images: ``images/stNN.png`` (the board rendered through
    ``camera`` at each station: defocus, sensor noise and 8-bit quantisation as in
    ``synth intrinsics``), ``robot_poses.csv`` (``T_base_ee``, ids = image stems),
    ``joints.csv`` with a ``robot`` (``q1_deg…``; ``robot_poses.csv`` is their forward
    kinematics), ``camera.yaml``, ``target.yaml`` and ``truth.yaml`` (X, Z, every true
    pose). Robot noise of ``regime`` perturbs the robot poses (or, with a robot, the
    logged joints by the regime's rotation σ in degrees); ``corrupt`` stations get a wrong
    robot pose (5° / 20 mm, or 5° on one joint). ``n_verify`` more stations of the same
    X and Z (never corrupted) are written the same way into ``verify/`` (``vNN`` ids), for
    ``calibkit handeye verify``."""
    import cv2

    from calibkit.camera import save_camera
    from calibkit.io import PoseTable, atomic_path, write_poses_csv, write_yaml
    from calibkit.io import provenance as made
    from calibkit.results import handeye_frame_names
    from calibkit.synthetic.intrinsics import BoardRenderer

    if regime not in (*HANDEYE_REGIMES, "none"):
        raise InputError(
            f"unknown noise regime {regime!r}; use {', '.join(HANDEYE_REGIMES)} or none"
        )
    rot_deg, trans_mm = HANDEYE_REGIMES.get(regime, {"robot": (0.0, 0.0)})["robot"]
    geo = synth_image_stations(
        setup, n_stations + n_verify, rng, camera, spec, robot=robot, distance_m=distance_m
    )
    ids_all = (
        *(f"st{k:02d}" for k in range(n_stations)),
        *(f"v{k:02d}" for k in range(n_verify)),
    )
    bad = (
        sorted(rng.choice(n_stations, size=min(corrupt, n_stations), replace=False).tolist())
        if corrupt
        else []
    )
    out = Path(out_dir)
    folders = [out] * n_stations + [out / "verify"] * n_verify
    for f in set(folders):
        (f / "images").mkdir(parents=True, exist_ok=True)
    renderer = BoardRenderer(camera, spec)
    for folder, name, T_ct in zip(folders, ids_all, geo["T_cam_target"], strict=True):
        img = renderer.render(T_ct, rng, blur_sigma_px=0.6, noise_sigma=1.5)
        with atomic_path(folder / "images" / f"{name}.png") as tmp:
            if not cv2.imwrite(str(tmp), img):
                raise InputError(f"could not write {tmp}")
    if robot is not None:
        revolute = np.array([j.type == "revolute" for j in robot.table.joints])
        noise = np.where(revolute, np.radians(rot_deg), 1e-3 * trans_mm)  # a joint's own unit
        q = geo["joints"] + noise * rng.normal(size=geo["joints"].shape)
        lo, hi = robot._limits()
        margin = np.where(revolute, 1e-6, 1e-7)  # the log is written to 1e-6 deg / mm
        q = np.clip(q, lo + margin, hi - margin)  # an arm never logs beyond its own limits
        for k in bad:
            j = int(rng.choice(np.flatnonzero(revolute))) if revolute.any() else 0
            q[k, j] += np.radians(5.0)
        T_be = robot.fk_many(q, check_limits=False)
    else:
        T_be = np.array([perturb_pose(T, rng, rot_deg, trans_mm) for T in geo["T_base_ee"]])
        for k in bad:
            axis = rng.normal(size=3)
            T_be[k] = T_be[k] @ make_transform(
                matrix_from_rotvec(np.radians(5) * axis / np.linalg.norm(axis)),
                0.02 * rng.normal(size=3) / np.sqrt(3),
            )
    for folder, sl in ((out, slice(0, n_stations)), (out / "verify", slice(n_stations, None))):
        ids = ids_all[sl]
        if not ids:
            continue
        if robot is not None:
            _write_joints(folder / "joints.csv", ids, q[sl], [j.type for j in robot.table.joints])
        write_poses_csv(
            folder / "robot_poses.csv", PoseTable(T=T_be[sl], ids=ids, name="T_base_ee")
        )
    ids = ids_all[:n_stations]
    prov = dict(provenance) if provenance is not None else made()
    save_camera(out / "camera.yaml", camera, extra=prov)
    write_yaml(out / "target.yaml", {**spec.to_dict(), **prov})
    xn, zn = handeye_frame_names(setup)
    doc = {
        "kind": "synth_handeye",
        **prov,
        "setup": setup,
        xn: geo["X"],
        zn: geo["Z"],
        "regime": regime,
        "robot": getattr(robot, "name", None),
        "robot_noise": {"joint_deg": rot_deg}
        if robot is not None
        else {"rotation_deg": rot_deg, "translation_mm": trans_mm},
        "corrupted_stations": [ids[k] for k in bad],
        "verify_stations": n_verify,
        "stations": [
            {
                "id": i,
                "T_base_ee": Tb,
                "T_cam_target": Tc,
                **({"joints_rad": q} if q is not None else {}),
            }
            for i, Tb, Tc, q in zip(
                ids_all,
                geo["T_base_ee"],
                geo["T_cam_target"],
                geo["joints"] if robot is not None else [None] * len(ids_all),
                strict=True,
            )
        ],
    }
    write_yaml(out / "truth.yaml", doc)
    return doc
