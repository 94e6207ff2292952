"""Stations of an arm whose real kinematics differ from its nominal table (ground truth for
:mod:`calibkit.kincal`): joint values, board poses and the true row errors.

Per joint the true table differs from the nominal one by a joint-offset error Δθ and a
twist error Δα (random sign, magnitude drawn in the level's angle range) and length errors
Δd, Δa (in its length range). The stations: joint values drawn within ±``reach`` of each
joint's range around its middle, the true flange pose from the true table, the board pose
through the true X and Z with board-pose noise (1σ per axis), and the joint values
reported with encoder noise. Pose level only: no visibility check (the camera may "see"
the board from behind), as for :func:`calibkit.synthetic.synth_handeye_stations`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from calibkit.geometry import invert_transform, make_transform, matrix_from_rotvec
from calibkit.synthetic.handeye import default_handeye_XZ

__all__ = ["KINEMATIC_ERROR_LEVELS", "make_kinematic_dataset", "synth_kinematic_stations"]

#: level → (angle error range deg, length error range mm) per row parameter.
KINEMATIC_ERROR_LEVELS = {
    "low": ((0.05, 0.2), (0.1, 0.4)),
    "typical": ((0.1, 0.5), (0.2, 1.0)),
    "high": ((0.3, 1.0), (0.5, 2.0)),
}


def _eye_to_hand_Z() -> np.ndarray:
    return make_transform(matrix_from_rotvec([0.1, -0.05, 0.4]), [0.01, -0.02, 0.06])


def synth_kinematic_stations(
    robot: Any,
    n_stations: int,
    rng: np.random.Generator,
    *,
    setup: str = "eye-in-hand",
    level: str = "typical",
    board_noise: tuple[float, float] = (0.05, 0.3),
    encoder_noise_deg: float = 0.005,
    reach: float = 0.6,
    tracker_noise_mm: float = 0.03,
) -> dict[str, Any]:
    """Returns ``Q`` (n, n_joints, rad/m, as reported), ``N`` (n, 4, 4) T_cam_target,
    ``delta`` (n_joints, 4) the true Δθ, Δd, Δa, Δα, ``X``, ``Z``, ``Q_true``. With
    ``setup="tracker"``: ``P`` (n, 3) a reflector on the flange measured by a laser tracker
    (m, tracker frame, isotropic noise ``tracker_noise_mm`` 1σ), ``X`` ``T_ee_tool`` (a
    random offset of 50–150 mm, mostly along the flange's z), ``Z`` ``T_tracker_base`` (the
    tracker 2–4 m from the base, random heading)."""
    from calibkit.kincal import fk_with_deltas

    if level not in KINEMATIC_ERROR_LEVELS:
        raise ValueError(f"unknown level {level!r}; use {', '.join(KINEMATIC_ERROR_LEVELS)}")
    (alo, ahi), (llo, lhi) = KINEMATIC_ERROR_LEVELS[level]
    table = robot.table
    nj = len(table.joints)
    sign = rng.choice([-1.0, 1.0], size=(nj, 4))
    delta = np.column_stack([
        np.radians(rng.uniform(alo, ahi, nj)), 1e-3 * rng.uniform(llo, lhi, nj),
        1e-3 * rng.uniform(llo, lhi, nj), np.radians(rng.uniform(alo, ahi, nj) / 2),
    ]) * sign  # fmt: skip
    lo = np.array([-np.pi if j.lower is None else j.lower for j in table.joints])
    hi = np.array([np.pi if j.upper is None else j.upper for j in table.joints])
    mid, half = (lo + hi) / 2, reach * (hi - lo) / 2
    Q_true = mid + rng.uniform(-1, 1, (n_stations, nj)) * half
    M = fk_with_deltas(table, delta, Q_true)
    types = np.array([j.type == "revolute" for j in table.joints])
    Q = Q_true + rng.normal(0, np.radians(encoder_noise_deg), Q_true.shape) * types
    if setup == "tracker":
        tool = np.array([*rng.uniform(-0.03, 0.03, 2), rng.uniform(0.05, 0.15)])
        X = make_transform(np.eye(3), tool)
        yaw = rng.uniform(-np.pi, np.pi)
        d = rng.uniform(2.0, 4.0)
        Z = make_transform(
            matrix_from_rotvec([rng.normal(0, 0.02), rng.normal(0, 0.02), yaw]),
            [d * np.cos(yaw + np.pi), d * np.sin(yaw + np.pi), rng.uniform(-0.5, 0.2)],
        )
        P = (Z[:3, :3] @ (M[:, :3, :3] @ tool + M[:, :3, 3]).T).T + Z[:3, 3]
        P = P + rng.normal(0, 1e-3 * tracker_noise_mm, P.shape)
        return {"Q": Q, "Q_true": Q_true, "P": P, "delta": delta, "X": X, "Z": Z, "setup": setup}
    X, Z = (
        default_handeye_XZ(setup)
        if setup == "eye-in-hand"
        else (default_handeye_XZ(setup)[0], _eye_to_hand_Z())
    )
    if setup == "eye-to-hand":
        M = invert_transform(M)
    N = invert_transform(X) @ invert_transform(M) @ Z
    sr, st = np.radians(board_noise[0]), 1e-3 * board_noise[1]
    for k in range(n_stations):
        D = make_transform(matrix_from_rotvec(rng.normal(0, sr, 3)), rng.normal(0, st, 3))
        N[k] = N[k] @ D
    return {"Q": Q, "Q_true": Q_true, "N": N, "delta": delta, "X": X, "Z": Z, "setup": setup}


def make_kinematic_dataset(
    out: Any,
    robot: Any,
    setup: str,
    n_stations: int,
    rng: np.random.Generator,
    *,
    level: str = "typical",
    provenance: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``joints.csv`` (q1_deg…, as the encoders report them), ``target_poses.csv``
    (T_cam_target; for ``setup="tracker"`` ``positions.csv``, the reflector in the
    tracker frame, mm), ``robot_poses.csv`` (the NOMINAL table's FK of the reported joints —
    what a controller reports) and ``truth.yaml`` (X, Z, the true row errors in deg / mm)
    into the folder ``out``; returns the truth."""
    from pathlib import Path

    from calibkit.io import PoseTable, csv_text, write_poses_csv, write_yaml

    d = Path(out)
    s = synth_kinematic_stations(robot, n_stations, rng, setup=setup, level=level)
    ids = tuple(f"st{k:02d}" for k in range(n_stations))
    nj = len(robot.table.joints)
    cols = [
        f"q{i + 1}_{'deg' if j.type == 'revolute' else 'mm'}"
        for i, j in enumerate(robot.table.joints)
    ]
    rows = []
    for k in range(n_stations):
        vals = [
            np.degrees(v) if j.type == "revolute" else 1000 * v
            for v, j in zip(s["Q"][k], robot.table.joints, strict=True)
        ]
        rows.append([ids[k], *(f"{v:.9f}" for v in vals)])
    (d / "joints.csv").write_text(csv_text(["id", *cols], rows, lineterminator="\n"))
    if setup == "tracker":
        pts = [[ids[k], *(f"{1000 * v:.6f}" for v in s["P"][k])] for k in range(n_stations)]
        (d / "positions.csv").write_text(
            csv_text(["id", "x_mm", "y_mm", "z_mm"], pts, lineterminator="\n")
        )
    else:
        write_poses_csv(d / "target_poses.csv", PoseTable(s["N"], ids, "T_cam_target"))
    write_poses_csv(
        d / "robot_poses.csv",
        PoseTable(robot.fk_many(s["Q"], check_limits=False), ids, "T_base_ee"),
    )
    from calibkit.geometry import quat_xyzw_from_matrix

    def tf(T: np.ndarray) -> dict[str, Any]:
        return {
            "translation_m": T[:3, 3].tolist(),
            "quaternion_xyzw": quat_xyzw_from_matrix(T[:3, :3]).tolist(),
        }

    truth = {
        "kind": "kinematic_truth", "robot": robot.name, "setup": setup, "level": level,
        **({"T_ee_tool": tf(s["X"]), "T_tracker_base": tf(s["Z"])} if setup == "tracker"
           else {"X": tf(s["X"]), "Z": tf(s["Z"])}),
        "row_errors": {
            j.name: {"dtheta_deg": float(np.degrees(s["delta"][i, 0])), "dd_mm": float(1000 * s["delta"][i, 1]),
                     "da_mm": float(1000 * s["delta"][i, 2]), "dalpha_deg": float(np.degrees(s["delta"][i, 3]))}
            for i, j in enumerate(robot.table.joints)
        },
        "noise": {"tracker_mm": 0.03, "encoder_deg": 0.005} if setup == "tracker"
        else {"board_deg": 0.05, "board_mm": 0.3, "encoder_deg": 0.005},
        **(provenance or {}),
    }  # fmt: skip
    assert nj == s["delta"].shape[0]
    write_yaml(d / "truth.yaml", truth)
    return truth
