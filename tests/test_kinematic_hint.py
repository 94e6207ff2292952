"""Systematic table error that looks like bad stations (issue 25 item 1): stations that
are single-joint sweeps around a home pose, an arm whose real table differs from the
nominal one; hand-eye with the nominal table excludes the sweeps' ends, and says that the
pattern is a kinematic error instead of excluding silently."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import run_cli

from calibkit.geometry import invert_transform, make_transform, matrix_from_rotvec
from calibkit.io import PoseTable, csv_text, write_poses_csv
from calibkit.kincal import fk_with_deltas
from calibkit.kinematics import load_robot
from calibkit.synthetic.handeye import default_handeye_XZ
from calibkit.workflows import kinematic_error_hint


def _sweeps(tmp: Path, seed: int) -> tuple[Path, Path]:
    """Joint log (deg, ids) and board poses of 37 stations: home, then each joint swept
    ±10/25/40°, seen by a fixed camera; the arm's rows off by 0.3-1° / 0.5-2 mm."""
    robot = load_robot("ur5e")
    rng = np.random.default_rng(seed)
    delta = np.column_stack(
        [
            np.radians(rng.uniform(0.3, 1.0, 6)),
            1e-3 * rng.uniform(0.5, 2, 6),
            1e-3 * rng.uniform(0.5, 2, 6),
            np.radians(rng.uniform(0.15, 0.5, 6)),
        ]
    ) * rng.choice([-1.0, 1.0], size=(6, 4))
    home = np.radians([0, -90, 90, -90, -90, 0])
    Q = [home]
    for j in range(6):
        for a in np.radians([-40, -25, -10, 10, 25, 40]):
            q = home.copy()
            q[j] += a
            Q.append(q)
    Q = np.array(Q)
    T_ee_base = invert_transform(fk_with_deltas(robot.table, delta, Q))
    X = default_handeye_XZ("eye-to-hand")[0]
    Z = make_transform(matrix_from_rotvec([0.1, -0.05, 0.4]), [0.01, -0.02, 0.06])
    N = invert_transform(X) @ invert_transform(T_ee_base) @ Z
    for k in range(len(N)):
        N[k] = N[k] @ make_transform(
            matrix_from_rotvec(rng.normal(0, np.radians(0.05), 3)), rng.normal(0, 3e-4, 3)
        )
    ids = tuple(f"s{k:02d}" for k in range(len(Q)))
    joints = tmp / "joints.csv"
    cols = ["id", *(f"q{i}_deg" for i in range(1, 7))]
    joints.write_text(csv_text(cols, [[i, *np.degrees(q)] for i, q in zip(ids, Q, strict=True)]))
    target = tmp / "target_poses.csv"
    write_poses_csv(target, PoseTable(N, ids, "T_cam_target"))
    return joints, target


def test_sweep_ends_excluded_are_named_a_kinematic_error(tmp_path: Path) -> None:
    named = 0
    for seed in (1, 3):
        d = tmp_path / str(seed)
        d.mkdir()
        joints, target = _sweeps(d, seed)
        code, out, err = run_cli(
            "handeye",
            "--setup",
            "eye-to-hand",
            "--joints",
            str(joints),
            "--robot",
            "ur5e",
            "--target-poses",
            str(target),
            "-o",
            str(d / "he.yaml"),
        )
        assert code == 0, err
        if "excluded as inconsistent" in out:
            assert "kinematic (DH table) error" in out and "robot calibrate" in out, out
            named += 1
    assert named >= 1  # these two arms both lose sweep ends to the consensus


def test_no_kinematic_hint_for_stations_excluded_at_random(tmp_path: Path) -> None:
    """Random configurations: never a sweep pattern; sweeps with stations excluded at
    random: rarely one (every excluded station must be a far end)."""
    rng = np.random.default_rng(0)
    Q = np.degrees(rng.uniform(-2, 2, (30, 6)))
    ids = [f"r{k:02d}" for k in range(30)]
    p = tmp_path / "j.csv"
    p.write_text(
        csv_text(
            ["id", *(f"q{i}_deg" for i in range(1, 7))],
            [[i, *q] for i, q in zip(ids, Q, strict=True)],
        )
    )
    hints = sum(
        kinematic_error_hint(p, list(rng.choice(ids, size=3, replace=False))) is not None
        for _ in range(300)
    )
    assert hints == 0, hints
    joints, _ = _sweeps(tmp_path, 5)
    ids = [f"s{k:02d}" for k in range(37)]
    hints = sum(
        kinematic_error_hint(joints, list(rng.choice(ids, size=3, replace=False))) is not None
        for _ in range(300)
    )
    assert hints <= 0.03 * 300, hints


def _session(tmp: Path, robot, delta, X, Z, Q, name: str) -> tuple[Path, Path]:
    M = fk_with_deltas(robot.table, delta, Q)
    N = invert_transform(X) @ invert_transform(M) @ Z
    rng = np.random.default_rng(len(name))
    for k in range(len(N)):
        N[k] = N[k] @ make_transform(
            matrix_from_rotvec(rng.normal(0, np.radians(0.05), 3)), rng.normal(0, 3e-4, 3)
        )
    ids = tuple(f"{name}{k:02d}" for k in range(len(Q)))
    joints = tmp / f"{name}_joints.csv"
    cols = ["id", *(f"q{i}_deg" for i in range(1, 7))]
    joints.write_text(csv_text(cols, [[i, *np.degrees(q)] for i, q in zip(ids, Q, strict=True)]))
    target = tmp / f"{name}_target_poses.csv"
    write_poses_csv(target, PoseTable(N, ids, "T_cam_target"))
    return joints, target


def test_second_session_and_sweep_warning(tmp_path: Path) -> None:
    """Issue 25 item 1: a second session checks the calibration across sessions (the board
    placed anew), and single-joint sweeps are warned about."""
    import yaml

    from calibkit.synthetic.kinematic import synth_kinematic_stations

    robot = load_robot("ur5e")
    truth = synth_kinematic_stations(robot, 40, np.random.default_rng(11), setup="eye-in-hand")
    X, Z, delta = truth["X"], truth["Z"], truth["delta"]
    j1, t1 = _session(tmp_path, robot, delta, X, Z, truth["Q_true"], "a")
    Q2 = robot.random_configurations(25, np.random.default_rng(12)) * 0.6
    Z2 = Z @ make_transform(matrix_from_rotvec([0, 0, 0.3]), [0.05, -0.02, 0.0])  # board moved
    j2, t2 = _session(tmp_path, robot, delta, X, Z2, Q2, "b")
    out = tmp_path / "cal.yaml"
    code, text, err = run_cli(
        "robot",
        "calibrate",
        "ur5e",
        "--joints",
        str(j1),
        "--target-poses",
        str(t1),
        "--setup",
        "eye-in-hand",
        "--folds",
        "0",
        "--test-joints",
        str(j2),
        "--test-target-poses",
        str(t2),
        "-o",
        str(out),
    )
    assert code == 0, err
    doc = yaml.safe_load(out.read_text())["calibration"]["test_session_board_position_rms_mm"]
    assert doc["stations"] == 25
    assert doc["calibrated_table"] < 0.5 * doc["nominal_table"], doc
    assert "second session (25 stations)" in text and "single-joint" not in err
    # sweeps: warned
    js, ts = _sweeps(tmp_path, 1)
    code, _, err = run_cli(
        "robot",
        "calibrate",
        "ur5e",
        "--joints",
        str(js),
        "--target-poses",
        str(ts),
        "--setup",
        "eye-to-hand",
        "--folds",
        "0",
        "-o",
        str(tmp_path / "s.yaml"),
    )
    assert code == 0, err
    assert "single-joint sweeps" in err and "--test-joints" in err
