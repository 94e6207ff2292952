"""URDFs shaped like the vendors' (issue 25 item 1, issue 32 item 3): continuous joints,
right angles printed to 4 decimals, a joint named like a link, planar and axis-less
joints, mimic joints, absurd origins, nameless joints, very long chains.

The files are written here from the shape of the published ones (Kinova's Gen3 URDF:
continuous joints 1/3/5/7, ``rpy="1.5708 …"`` with E-17 residues; AUBO / UFACTORY:
``1.5708`` / ``3.1416``); no vendor file is copied.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.kinematics import compare_with_urdf, load_robot, urdf_robot
from calibkit.urdf import MAX_URDF_JOINTS, read_urdf, urdf_chain

# Kinova Gen3 7-DOF: (xyz, rpy as the vendor prints them, continuous?, limit rad)
GEN3 = [
    ("0 0 0.15643", "3.1416 2.7629E-18 -4.9305E-36", True, None),
    ("0 0.005375 -0.12838", "1.5708 2.1343E-17 -1.1102E-16", False, 2.41),
    ("0 -0.21038 -0.006375", "-1.5708 1.2326E-32 -2.9122E-16", True, None),
    ("0 0.006375 -0.21038", "1.5708 -6.6954E-17 -1.6653E-16", False, 2.66),
    ("0 -0.20843 -0.006375", "-1.5708 2.2204E-16 -6.373E-17", True, None),
    ("0 0.00017505 -0.10593", "1.5708 9.2076E-28 -8.2157E-15", False, 2.23),
    ("0 -0.10593 -0.00017505", "-1.5708 -5.5511E-17 9.6396E-17", True, None),
]


def gen3_urdf(path: Path, *, tool_joint_name: str = "end_effector") -> Path:
    parts = ['<?xml version="1.0"?>', '<robot name="GEN3_URDF_V12">', '<link name="base_link"/>']
    for i, (xyz, rpy, cont, lim) in enumerate(GEN3, start=1):
        parent = (
            "base_link"
            if i == 1
            else f"{['', 'shoulder', 'half_arm_1', 'half_arm_2', 'forearm', 'spherical_wrist_1', 'spherical_wrist_2', 'bracelet'][i - 1]}_link"
        )
        child = f"{['', 'shoulder', 'half_arm_1', 'half_arm_2', 'forearm', 'spherical_wrist_1', 'spherical_wrist_2', 'bracelet'][i]}_link"
        parts.append(f'<link name="{child}"/>')
        limit = (
            '<limit effort="39" velocity="0.8727"/>'
            if cont
            else f'<limit lower="{-lim}" upper="{lim}" effort="39" velocity="0.8727"/>'
        )
        parts.append(
            f'<joint name="joint_{i}" type="{"continuous" if cont else "revolute"}">'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><parent link="{parent}"/><child link="{child}"/>'
            f'<axis xyz="0 0 1"/>{limit}</joint>'
        )
    parts.append('<link name="end_effector_link"/>')
    parts.append(
        f'<joint name="{tool_joint_name}" type="fixed">'
        '<origin xyz="0 0 -0.0615250000000001" rpy="3.14159265358979 1.09937075168372E-32 0"/>'
        '<parent link="bracelet_link"/><child link="end_effector_link"/></joint>'
    )
    parts.append("</robot>")
    path.write_text("\n".join(parts) + "\n")
    return path


def serial_urdf(
    path: Path,
    n: int,
    *,
    rpy: str = "1.5708 0 0",
    kind: str = "revolute",
    joint: str = "",
    tip_joint: str = "tj",
) -> Path:
    """A serial chain of ``n`` joints; ``joint`` is extra XML inside joint j1."""
    out = ['<robot name="arm">', '<link name="base_link"/>']
    for i in range(n):
        par = "base_link" if i == 0 else f"l{i - 1}"
        lim = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
        extra = joint if i == 1 else ""
        out.append(
            f'<link name="l{i}"/><joint name="j{i}" type="{kind if i == 1 else "revolute"}">'
            f'<parent link="{par}"/><child link="l{i}"/><origin xyz="0 0.01 0.1" rpy="{rpy}"/>'
            f'<axis xyz="0 0 1"/>{lim}{extra}</joint>'
        )
    out.append(
        f'<link name="tool0"/><joint name="{tip_joint}" type="fixed"><parent link="l{n - 1}"/>'
        '<child link="tool0"/></joint></robot>'
    )
    path.write_text("\n".join(out))
    return path


def test_continuous_joints_counted_once(tmp_path: Path) -> None:
    urdf = gen3_urdf(tmp_path / "GEN3-7DOF.urdf")
    chain = urdf_chain(urdf, tip="end_effector_link")
    assert chain.n_joints == 7 and chain.model.nq == 11  # 4 continuous joints: cos, sin
    table_yaml = tmp_path / "gen3.yaml"
    code, out, err = run_cli(
        "robot", "convert", str(urdf), str(table_yaml), "--tip-link", "end_effector_link"
    )
    assert code == 0, err
    assert "7 joints" in out
    code, out, err = run_cli(
        "robot", "check", str(table_yaml), "--urdf", str(urdf), "--tip-link", "end_effector_link"
    )
    assert code == 0, out + err
    assert "consistent with the URDF's rounded angles" in out and "check: PASS" in out


def test_rounded_right_angles_snapped_and_proved(tmp_path: Path) -> None:
    urdf = gen3_urdf(tmp_path / "gen3.urdf")
    ut = read_urdf(urdf)
    assert ut.rounding.count == 8 and ut.rounding.fewest_decimals == 4  # + 3.14159265358979
    assert ut.rounding.max_rad == pytest.approx(abs(3.1416 - np.pi), rel=1e-6)
    with pytest.warns(Warning, match="printed rounded"):
        robot = urdf_robot(urdf, tip="end_effector_link")
    chain = urdf_chain(urdf, tip="end_effector_link")
    written = chain.as_written()
    Q = robot.random_configurations(50, np.random.default_rng(1))
    diff = np.abs(robot.fk_many(Q) - written.fk_many(Q))[:, :3, 3].max()
    # the rounding of 1.5708 (3.7e-6 rad) and 3.1416 (7.3e-6 rad) over ~1 m of arm
    assert 1e-7 < diff < 5e-5
    # a calibrated angle (7 decimals, 4e-4 rad off 90°) is the user's and stays
    assert read_urdf(serial_urdf(tmp_path / "cal.urdf", 6, rpy="1.5711963 0 0")).rounding.count == 0


@pytest.mark.parametrize("rpy", ["1.5708 0 0", "3.1416 0 1.5708", "-1.571 0 0"])
def test_dh_of_rounded_files_and_fk(tmp_path: Path, rpy: str) -> None:
    urdf = serial_urdf(tmp_path / "aubo.urdf", 6, rpy=rpy)
    code, _, err = run_cli("robot", "convert", str(urdf), str(tmp_path / "t.yaml"), "--to", "dh")
    assert code == 0, err
    code, _out, err = run_cli("fk", "--robot", str(urdf), "--joints", "0,0.1,0.2,0,0,0")
    assert code == 0, err


def test_shipped_table_vs_rounded_vendor_file(tmp_path: Path) -> None:
    """A table with exact right angles against a vendor file that rounded them: PASS as
    consistent; an arm that really differs still fails (exit 3)."""
    urdf = gen3_urdf(tmp_path / "gen3.urdf")
    robot = urdf_robot(urdf, tip="end_effector_link")  # exact right angles
    c = compare_with_urdf(robot, urdf, tip_link="end_effector_link", rng=np.random.default_rng(0))
    assert c.max_position_error_m > 1e-6  # at the default tolerance the raw file fails
    assert c.max_position_error_exact_m < 1e-9 and c.passed()
    other = tmp_path / "other.yaml"
    assert run_cli("robot", "convert", str(serial_urdf(tmp_path / "o.urdf", 7)), str(other))[0] == 0
    code, out, _ = run_cli(
        "robot", "check", str(other), "--urdf", str(urdf), "--tip-frame", "end_effector_link"
    )
    assert code == 3 and "FAIL" in out


def test_joint_named_like_a_link(tmp_path: Path) -> None:
    urdf = gen3_urdf(tmp_path / "g.urdf", tool_joint_name="end_effector_link")
    code, _out, err = run_cli(
        "fk", "--robot", str(urdf), "--tip-frame", "end_effector_link", "--joints", "0,0,0,0,0,0,0"
    )
    assert code == 0, err
    # exported URDFs load back
    code, _, err = run_cli(
        "robot",
        "export",
        str(urdf),
        "--tip-frame",
        "end_effector_link",
        "--to",
        "urdf",
        "-o",
        str(tmp_path / "back.urdf"),
    )
    assert code == 0, err
    assert urdf_chain(tmp_path / "back.urdf", tip="flange").n_joints == 7


def test_link_errors_list_links_only(tmp_path: Path) -> None:
    urdf = gen3_urdf(tmp_path / "g.urdf")
    code, _, err = run_cli(
        "fk", "--robot", str(urdf), "--tip-frame", "nope", "--joints", "0,0,0,0,0,0,0"
    )
    assert_one_line_error(code, err, "nope")
    listed = err.split("links:")[1]
    assert "joint_1" not in listed and "bracelet_link" in listed


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"kind": "planar"}, "planar"),
        ({"kind": "floating"}, "floating"),
        ({"joint": '<axis xyz="0 0 0"/>'}, "no direction"),
        ({"joint": '<mimic joint="j0" multiplier="2"/>'}, "mimics j0"),
        ({"rpy": "1e300 0 1e300"}, "beyond any robot"),
        ({"tip_joint": ""}, "without a name"),
    ],
)
def test_odd_urdfs_refused_in_one_line(tmp_path: Path, kwargs: dict, words: str) -> None:
    if "joint" in kwargs and kwargs["joint"].startswith("<axis"):
        p = serial_urdf(tmp_path / "a.urdf", 3)
        p.write_text(p.read_text().replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 2))
    else:
        p = serial_urdf(tmp_path / "a.urdf", 3, **kwargs)
    for argv in (
        ["fk", "--robot", str(p), "--joints", "0,0,0"],
        ["robot", "convert", str(p), str(tmp_path / "o.yaml")],
    ):
        code, _, err = run_cli(*argv)
        assert_one_line_error(code, err, words)
        assert not (tmp_path / "o.yaml").exists()


def test_mimic_off_the_chain_is_fine(tmp_path: Path) -> None:
    p = serial_urdf(tmp_path / "g.urdf", 3)
    text = p.read_text().replace(
        "</robot>",
        '<link name="finger"/><joint name="fj" type="prismatic"><parent link="l2"/>'
        '<child link="finger"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="1" '
        'velocity="1"/><mimic joint="j2" multiplier="0.01"/></joint></robot>',
    )
    p.write_text(text)
    assert urdf_chain(p, tip="tool0").n_joints == 3


def test_long_chains(tmp_path: Path) -> None:
    big = serial_urdf(tmp_path / "big.urdf", MAX_URDF_JOINTS + 5)
    code, _, err = run_cli("fk", "--robot", str(big), "--joints", "0")
    assert_one_line_error(code, err, "joints", "at most")
    p200 = serial_urdf(tmp_path / "c200.urdf", 200, rpy="0.3 0.1 0.2")
    code, out, err = run_cli("robot", "convert", str(p200), str(tmp_path / "c200.yaml"))
    assert code == 0, err
    assert "200 joints" in out and "…" in out
    assert float(out.split("configurations: ")[1].split(" m")[0]) < 1e-9


def test_fk_no_limits_honoured() -> None:
    code, _out, err = run_cli("fk", "--robot", "panda", "--joints", "1,2,3,4,5,6,7", "--no-limits")
    assert code == 0, err
    assert "full turn" in err and "used as given" in err
    code, _, err = run_cli("fk", "--robot", "panda", "--joints", "1,2,3,4,5,6,7")
    assert code == 2
    r = load_robot("panda")
    assert np.allclose(
        r.fk([1, 2, 3, 4, 5, 6, 7], check_limits=False), r.table.fk_reference([1, 2, 3, 4, 5, 6, 7])
    )
