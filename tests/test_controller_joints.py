"""Controller joint maps (issue 25 item 1): a robot table states how the arm's controller
reports its joints (sign, offset, coupling: FANUC's J3 is coupled to J2), so a controller
log is read as it is; and a log that fits the table badly is checked against the usual
mistakes, naming the one that fits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_one_line_error, run_cli

from calibkit.geometry import invert_transform
from calibkit.io import PoseTable, csv_text, read_poses_csv, write_poses_csv
from calibkit.kinematics import load_robot, load_robot_table
from calibkit.synthetic.handeye import default_handeye_XZ


def _log(tmp: Path, seed: int = 0, n: int = 20) -> tuple[np.ndarray, np.ndarray, Path]:
    """True table joint values, and the controller's (J3 reported as q3 - q2, J5 reversed,
    J1 zero 10° off: table q1 = J1 + 10°), written as the controller log."""
    robot = load_robot("ur5e")
    Q = robot.random_configurations(n, np.random.default_rng(seed)) * 0.6
    C = Q.copy()
    C[:, 2] = Q[:, 2] - Q[:, 1]
    C[:, 4] = -Q[:, 4]
    C[:, 0] = Q[:, 0] - np.radians(10)
    ids = [f"p{k:02d}" for k in range(n)]
    p = tmp / "controller_joints.csv"
    cols = ["id", *(f"q{i}_deg" for i in range(1, 7))]
    p.write_text(csv_text(cols, [[i, *np.degrees(c)] for i, c in zip(ids, C, strict=True)]))
    return Q, C, p


def _table_with_controller(tmp: Path) -> Path:
    doc = load_robot("ur5e").table.to_dict(length_unit="mm", angle_unit="deg")
    doc["controller"] = {
        "joints": [
            {"offset": 10},
            {},
            {"coupling": {"J2": 1}},
            {},
            {"sign": -1},
            {},
        ]
    }
    p = tmp / "ur5e_fanuc_style.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_controller_log_read_through_the_table(tmp_path: Path) -> None:
    Q, _, log = _log(tmp_path)
    table = _table_with_controller(tmp_path)
    code, _, err = run_cli(
        "fk", "--robot", str(table), "--joints-csv", str(log), "-o", str(tmp_path / "p.csv")
    )
    assert code == 0, err
    got = np.asarray(read_poses_csv(tmp_path / "p.csv").T)
    np.testing.assert_allclose(got, load_robot("ur5e").fk_many(Q), atol=1e-9)
    # the block survives a round trip, and robot convert keeps it
    t = load_robot_table(table)
    assert t.controller is not None
    np.testing.assert_allclose(t.table_joints(np.zeros(6)), np.radians([10, 0, 0, 0, 0, 0]))
    code, _, err = run_cli(
        "robot", "convert", str(table), str(tmp_path / "mdh.yaml"), "--to", "mdh"
    )
    assert code == 0, err
    t2 = load_robot_table(tmp_path / "mdh.yaml")
    np.testing.assert_allclose(t2.controller.A, t.controller.A)
    np.testing.assert_allclose(t2.controller.b, t.controller.b, atol=1e-12)


def _board_poses(tmp: Path, Q: np.ndarray) -> Path:
    X, Z = default_handeye_XZ("eye-in-hand")
    M = load_robot("ur5e").fk_many(Q)
    N = invert_transform(X) @ invert_transform(M) @ Z
    p = tmp / "target_poses.csv"
    write_poses_csv(p, PoseTable(N, tuple(f"p{k:02d}" for k in range(len(Q))), "T_cam_target"))
    return p


def test_the_usual_controller_mistake_is_named(tmp_path: Path) -> None:
    robot = load_robot("ur5e")
    Q = robot.random_configurations(20, np.random.default_rng(3)) * 0.6
    C = Q.copy()
    C[:, 2] = Q[:, 2] - Q[:, 1]  # FANUC: the controller's J3 is q3 - q2
    log = tmp_path / "j.csv"
    cols = ["id", *(f"q{i}_deg" for i in range(1, 7))]
    log.write_text(csv_text(cols, [[f"p{k:02d}", *np.degrees(c)] for k, c in enumerate(C)]))
    target = _board_poses(tmp_path, Q)
    args = ["--joints", str(log), "--target-poses", str(target), "-o", str(tmp_path / "he.yaml")]
    code, _, err = run_cli("handeye", "--setup", "eye-in-hand", "--robot", "ur5e", *args)
    assert_one_line_error(code, err, "J3 is reported coupled to J2", "coupling: {J2: 1}")
    assert not (tmp_path / "he.yaml").exists()
    # stated in the table, the same log calibrates
    doc = robot.table.to_dict(length_unit="mm", angle_unit="deg")
    doc["controller"] = {"joints": [{}, {}, {"coupling": {"J2": 1}}, {}, {}, {}]}
    table = tmp_path / "t.yaml"
    table.write_text(yaml.safe_dump(doc))
    code, _, err = run_cli("handeye", "--setup", "eye-in-hand", "--robot", str(table), *args)
    assert code == 0, err


@pytest.mark.parametrize(
    ("block", "words"),
    [
        ({"joints": [{}]}, "list of 6 entries"),
        ({"joints": [{"sign": 2}, {}, {}, {}, {}, {}]}, "sign must be 1 or -1"),
        ({"joints": [{"coupling": {"J9": 1}}, {}, {}, {}, {}, {}]}, "not another joint"),
        ({"joints": [{}, {"coupling": {"J1": -1}}, {"gain": 1}, {}, {}, {}]}, "unknown key"),
        (
            {
                "joints": [
                    {"coupling": {"J2": 1}},
                    {"coupling": {"J1": 1}},
                    {},
                    {},
                    {},
                    {},
                ]
            },
            "singular",
        ),
    ],
)
def test_bad_controller_blocks(tmp_path: Path, block: dict, words: str) -> None:
    doc = load_robot("ur5e").table.to_dict(length_unit="mm", angle_unit="deg")
    doc["controller"] = block
    table = tmp_path / "t.yaml"
    table.write_text(yaml.safe_dump(doc))
    code, _, err = run_cli("fk", "--robot", str(table), "--joints", "0,0,0,0,0,0")
    assert_one_line_error(code, err, words)
