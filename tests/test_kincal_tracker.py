"""Position-only (laser-tracker) kinematic calibration and held-out by region of joint
space (issue 25 item 1)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_one_line_error, run_cli

from calibkit.errors import DegenerateError, InputError
from calibkit.io import read_positions_csv
from calibkit.kincal import (
    calibrate_kinematics,
    cluster_folds,
    effective_truth,
    nominal_handeye,
    tracker_start,
)
from calibkit.kinematics import load_robot
from calibkit.synthetic.kinematic import synth_kinematic_stations


@pytest.mark.parametrize("name,seed", [("ur5e", 11), ("xarm6", 12), ("panda", 13)])
def test_tracker_errors_match_the_truth(name: str, seed: int) -> None:
    robot = load_robot(name)
    s = synth_kinematic_stations(robot, 45, np.random.default_rng(seed), setup="tracker")
    X0, Z0 = nominal_handeye(robot, s["Q"], s["P"], "tracker")
    # the start is within a few mm of the truth from the nominal table alone
    assert np.linalg.norm(X0[:3, 3] - s["X"][:3, 3]) < 5e-3
    res = calibrate_kinematics("tracker", robot.table, s["Q"], s["P"], X0, Z0)
    truth = effective_truth(robot.table, s, X0, Z0, list(res.deltas))
    z = np.array([(res.deltas[k] - truth[k]) / res.sigma[k] for k in res.deltas])
    assert len(z) >= 10 and np.mean(np.abs(z) < 3) >= 0.9 and np.max(np.abs(z)) < 5, z
    # one point measures no orientation: what acts after the last joint's rotation (the
    # whole row in DH, its θ and d in modified DH) is the tool point's, named
    last = robot.table.joints[-1].name
    after = ("dtheta", "dd", "da", "dalpha") if robot.table.convention == "dh" else ("dtheta", "dd")
    for d in after:
        assert "absorbed by the tool point" in res.fixed[f"{last}.{d}"], res.fixed
    assert any("position-only" in w and f"{last}.dtheta" in w for w in res.warnings)
    assert not set(res.fixed) & set(res.deltas)
    assert np.isnan(res.rms_nominal[1]) and res.rms_calibrated[0] < 0.1 * res.rms_nominal[0]
    # predicted points: the calibrated chain reaches tracker noise + encoder noise
    assert res.noise["sigma_position_mm"] < 0.2


def test_tracker_start_refuses_coplanar_points() -> None:
    robot = load_robot("ur5e")
    s = synth_kinematic_stations(robot, 20, np.random.default_rng(1), setup="tracker")
    P = s["P"].copy()
    P[:, 2] = P[0, 2]  # every point on one plane
    with pytest.raises(DegenerateError, match="coplanar"):
        tracker_start(robot.table, s["Q"], P)


def test_read_positions_csv(tmp_path: Path) -> None:
    f = tmp_path / "p.csv"
    f.write_text("id,x_mm,y_mm,z_mm\na,1000,2000,-300\nb,1,2,3\n")
    t = read_positions_csv(f)
    assert t.ids == ("a", "b") and np.allclose(t.P[0], [1.0, 2.0, -0.3])
    f.write_text("id,x,y,z\na,1000,2000,-300\n")
    with pytest.raises(InputError, match="do not state their unit"):
        read_positions_csv(f)
    assert np.allclose(read_positions_csv(f, unit="mm").P[0], [1.0, 2.0, -0.3])
    f.write_text("id,x_m,y_m,z_m\na,1000,2000,-300\n")
    with pytest.raises(InputError, match="look like millimetres"):
        read_positions_csv(f)
    f.write_text("id,x_m,y_m,z_m\na,1,2,3\na,1,2,3\n")
    with pytest.raises(InputError, match="repeats line"):
        read_positions_csv(f)
    f.write_text("x_m,y_m,z_m\n1,2,3\n")
    with pytest.raises(InputError, match="id column"):
        read_positions_csv(f)


def test_robot_calibrate_tracker_cli(tmp_path: Path) -> None:
    d, d2 = tmp_path / "lt", tmp_path / "lt2"
    for out, seed in ((d, 5), (d2, 6)):
        code, _, err = run_cli("synth", "handeye", "--setup", "tracker", "--robot", "ur5e", "--kinematic-error",
                               "typical", "--stations", "36", "--out", str(out), "--seed", str(seed))  # fmt: skip
        assert code == 0, err
    out = tmp_path / "cal.yaml"
    base = ["robot", "calibrate", "ur5e", "--joints", str(d / "joints.csv")]
    code, text, err = run_cli(
        *base, "--positions", str(d / "positions.csv"), "--folds", "4", "-o", str(out)
    )
    assert code == 0, err
    assert "the tool point and the tracker pose" in text and "absorbed by the tool point" in text
    assert "whole regions of joint space" in text
    doc = yaml.safe_load(out.read_text())
    cal = doc["calibration"]
    truth = yaml.safe_load((d / "truth.yaml").read_text())
    tool = np.array(cal["T_ee_tool"]["translation_m"])
    # the tool point absorbs the last row: within the last row's errors of the truth (≤ 1 mm per axis)
    assert np.abs(tool - truth["T_ee_tool"]["translation_m"]).max() < 2e-3
    assert cal["residual_rms_calibrated"]["rotation_deg"] is None
    for key in ("heldout_board_position_rms_mm", "heldout_by_joint_region_rms_mm"):
        assert cal[key]["calibrated_table"] < 0.3 * cal[key]["nominal_table"], cal[key]
    # a second session of another arm (different errors) must not look calibrated: the
    # positions of d2 belong to another arm's errors, so the gain on it is small or negative
    code, text, err = run_cli(*base, "--positions", str(d / "positions.csv"), "--folds", "0",
                              "--test-joints", str(d2 / "joints.csv"), "--test-positions",
                              str(d2 / "positions.csv"), "-o", str(out))  # fmt: skip
    assert code == 0, err
    t = yaml.safe_load(out.read_text())["calibration"]["test_session_board_position_rms_mm"]
    assert t["stations"] == 36 and t["calibrated_table"] > 0.5 * t["nominal_table"], t
    # wrong combinations are named
    for extra, msg in (
        (["--positions", str(d / "positions.csv"), "--setup", "eye-in-hand"], "fixed tracker"),
        (["--positions", str(d / "positions.csv"), "--target-poses", str(d / "positions.csv"),
          "--setup", "eye-in-hand"], "got --target-poses and --positions"),
        (["--positions", str(d / "positions.csv"), "--test-joints", str(d2 / "joints.csv")], "--test-positions"),
    ):  # fmt: skip
        code, _, err = run_cli(*base, *extra, "-o", str(out))
        assert_one_line_error(code, err, msg)
    code, _, err = run_cli("synth", "handeye", "--setup", "tracker", "--out", str(tmp_path / "x"))
    assert_one_line_error(code, err, "--kinematic-error")


def _sweeps(robot, rng: np.random.Generator, n: int) -> np.ndarray:
    """Single-joint sweeps of ±60° around one configuration, as a laser-tracker session."""
    home = np.array([0.5 * ((j.lower or -np.pi) + (j.upper or np.pi)) for j in robot.table.joints])
    Q = np.tile(home + rng.normal(0, 0.1, len(home)), (n, 1))
    for k in range(n):
        Q[k, k % Q.shape[1]] += np.radians(rng.uniform(-60, 60))
    return Q


def test_cluster_folds_are_regions_of_joint_space() -> None:
    robot = load_robot("ur5e")
    Q = _sweeps(robot, np.random.default_rng(0), 48)
    folds = cluster_folds(Q, 5)
    assert sorted(np.concatenate(folds).tolist()) == list(range(48))  # a partition
    assert [f.tolist() for f in folds] == [f.tolist() for f in cluster_folds(Q, 5)]  # deterministic
    Y = Q / Q.std(axis=0)
    for f in folds:  # each fold is compact: nearer its own centre than the set's spread
        within = np.linalg.norm(Y[f] - Y[f].mean(axis=0), axis=1).mean()
        assert within < np.linalg.norm(Y - Y.mean(axis=0), axis=1).mean()
    # and it is a region: every station of a fold is nearer that fold's centre than any other's
    C = np.array([Y[f].mean(axis=0) for f in folds])
    for k, f in enumerate(folds):
        assert (np.argmin(np.linalg.norm(Y[f][:, None] - C[None], axis=2), axis=1) == k).all()
