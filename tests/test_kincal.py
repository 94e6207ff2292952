"""Kinematic calibration against synthetic arms with known row errors (issue 20)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_one_line_error, run_cli

from calibkit.kincal import calibrate_kinematics, effective_truth, heldout_errors, nominal_handeye
from calibkit.kinematics import load_robot
from calibkit.synthetic.kinematic import synth_kinematic_stations


def _setup(name: str, setup: str, n: int, seed: int):
    robot = load_robot(name)
    s = synth_kinematic_stations(robot, n, np.random.default_rng(seed), setup=setup)
    return robot, s, *nominal_handeye(robot, s["Q"], s["N"], setup)


@pytest.mark.parametrize("name,setup", [("ur5e", "eye-in-hand"), ("xarm6", "eye-to-hand")])
def test_identified_errors_match_the_truth(name: str, setup: str) -> None:
    robot, s, X0, Z0 = _setup(name, setup, 40, 7)
    res = calibrate_kinematics(setup, robot.table, s["Q"], s["N"], X0, Z0)
    truth = effective_truth(robot.table, s, X0, Z0, list(res.deltas))
    z = np.array([(res.deltas[k] - truth[k]) / res.sigma[k] for k in res.deltas])
    assert len(z) >= 12 and np.mean(np.abs(z) < 3) >= 0.9 and np.max(np.abs(z)) < 5, z
    # structural dependencies are fixed and named, never reported
    j0, jn = robot.table.joints[0].name, robot.table.joints[-1].name
    if setup == "eye-in-hand":
        assert (
            "absorbed by Z" in res.fixed[f"{j0}.dtheta"]
            and "absorbed by X" in res.fixed[f"{jn}.dtheta"]
        )
    assert not set(res.fixed) & set(res.deltas)
    assert res.rms_calibrated[0] < 0.2 * res.rms_nominal[0]


def test_heldout_accuracy_gap_closed() -> None:
    robot, s, X0, Z0 = _setup("rm65b", "eye-in-hand", 35, 8)
    nom, cal = heldout_errors("eye-in-hand", robot.table, s["Q"], s["N"], X0, Z0, folds=4)
    floor = 0.3 * np.sqrt(3)  # mm: the board-position noise (0.3 mm per axis)
    assert nom > 3 * floor and cal - floor < 0.2 * (nom - floor), (nom, cal)


def test_robot_calibrate_cli(tmp_path: Path) -> None:
    d = tmp_path / "kin"
    code, _, err = run_cli("synth", "handeye", "--setup", "eye-in-hand", "--robot", "ur5e", "--kinematic-error",
                           "typical", "--stations", "30", "--out", str(d), "--seed", "3")  # fmt: skip
    assert code == 0, err
    out, urdf = tmp_path / "cal.yaml", tmp_path / "cal.urdf"
    code, text, err = run_cli("robot", "calibrate", "ur5e", "--joints", str(d / "joints.csv"), "--target-poses",
                              str(d / "target_poses.csv"), "--setup", "eye-in-hand", "--folds", "3",
                              "-o", str(out), "--urdf", str(urdf))  # fmt: skip
    assert code == 0, err
    assert (
        "held-out board position RMS" in text and "fixed: not identifiable: absorbed by Z" in text
    )
    doc = yaml.safe_load(out.read_text())
    assert doc["kind"] == "robot" and doc["calibration"]["identified"]
    cal = load_robot(out)  # the corrected table is a robot like any other
    u = load_robot(urdf, base_frame="base", tip_frame="flange")
    Q = cal.random_configurations(50, np.random.default_rng(0))
    assert np.abs(cal.fk_many(Q) - u.fk_many(Q)).max() < 1e-12
    held = doc["calibration"]["heldout_board_position_rms_mm"]
    assert held["calibrated_table"] < 0.3 * held["nominal_table"]
    # board poses without joint values are named, not dropped silently (issue 32 item 6)
    lines = (d / "joints.csv").read_text().splitlines()
    (tmp_path / "most.csv").write_text("\n".join(lines[:-4]) + "\n")
    code, _, err = run_cli(
        "robot",
        "calibrate",
        "ur5e",
        "--joints",
        str(tmp_path / "most.csv"),
        "--target-poses",
        str(d / "target_poses.csv"),
        "--setup",
        "eye-in-hand",
        "--folds",
        "0",
        "-o",
        str(tmp_path / "m.yaml"),
    )
    assert code == 0, err
    assert "4 board pose(s) have no joint values and are left out" in err
    # too few stations: a clear error
    lines = (d / "joints.csv").read_text().splitlines()[:9]
    (tmp_path / "few.csv").write_text("\n".join(lines) + "\n")
    code, _, err = run_cli("robot", "calibrate", "ur5e", "--joints", str(tmp_path / "few.csv"), "--target-poses",
                           str(d / "target_poses.csv"), "--setup", "eye-in-hand", "-o", str(tmp_path / "x.yaml"))  # fmt: skip
    assert_one_line_error(code, err, "at least 12")
    assert not (tmp_path / "x.yaml").exists()


def test_robot_export_urdf(tmp_path: Path) -> None:
    code, _, err = run_cli(
        "robot", "export", "panda", "--to", "urdf", "-o", str(tmp_path / "p.urdf")
    )
    assert code == 0, err
    code, out, err = run_cli("robot", "check", "panda", "--urdf", str(tmp_path / "p.urdf"))
    assert code == 0 and "PASS" in out, out + err
