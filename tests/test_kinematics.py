"""Kinematics: reference FK values, DH <-> MD-H, pinocchio vs textbook products, URDF checks."""

from __future__ import annotations

import site
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from calibkit import geometry as g
from calibkit.errors import CalibkitWarning, InputError
from calibkit.kinematics import (
    Joint,
    Robot,
    RobotTable,
    compare_with_urdf,
    load_robot,
    load_robot_table,
    read_joints_csv,
    robot_names,
)


def _erd_robots() -> Path | None:
    """The robots folder of the example-robot-data package (cmeel layout), if installed."""
    for sp in [*site.getsitepackages(), site.getusersitepackages()]:
        p = Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if p.is_dir():
            return p
    return None


def test_library():
    assert set(robot_names()) >= {"rm65b", "panda", "ur5", "ur5e"}
    for name in robot_names():
        assert load_robot(name).table.source, f"{name} states no source"


def test_rm65b_zero_pose():
    T = load_robot("rm65b").fk(np.zeros(6))
    assert np.allclose(T[:3, 3], [0.0, 0.0, 0.8505], atol=1e-12)


def test_panda_reference_values(shared_datasets):
    """FK values from ../shared/datasets/robot_kinematics/dh_tables.yaml (computed there and
    cross-checked against the URDF)."""
    from calibkit.io import read_yaml

    ref = read_yaml(shared_datasets / "robot_kinematics" / "dh_tables.yaml")["fk_checks"]
    robots = {"panda": load_robot("panda"), "ur5e": load_robot("ur5e"), "ur5": load_robot("ur5")}
    for key, case in ref.items():
        r = robots[key.split("_")[0]]
        T = r.fk(case["q"], check_limits=False)
        assert np.allclose(T[:3], np.array(case["T"]), atol=1e-6), key


def test_panda_flange_zero_published():
    T = load_robot("panda").fk(np.zeros(7), check_limits=False)
    assert np.allclose(
        T, [[1, 0, 0, 0.088], [0, -1, 0, 0], [0, 0, -1, 0.926], [0, 0, 0, 1]], atol=1e-12
    )


@pytest.mark.parametrize("name", ["rm65b", "panda", "ur5", "ur5e"])
def test_pinocchio_matches_textbook_product_and_batch(name, rng):
    r = load_robot(name)
    Q = r.random_configurations(50, rng)
    batch = r.fk_many(Q)
    for k, q in enumerate(Q):
        ref = r.table.fk_reference(q)
        assert np.allclose(r.fk(q), ref, atol=1e-12)
        assert np.allclose(batch[k], ref, atol=1e-12)


@pytest.mark.parametrize("name", ["rm65b", "panda", "ur5", "ur5e"])
def test_dh_mdh_conversion_same_kinematics(name, rng):
    t = load_robot(name).table
    other = t.to_dh() if t.convention == "mdh" else t.to_mdh()
    assert other.convention != t.convention
    back = other.to_mdh() if t.convention == "mdh" else other.to_dh()
    Q = Robot(t).random_configurations(200, rng)
    for R in (Robot(other), Robot(back)):
        assert np.abs(R.fk_many(Q) - Robot(t).fk_many(Q)).max() < 1e-12


def test_prismatic_joint_and_offsets():
    # A Cartesian-ish test arm: revolute about z, then prismatic along the new z, with offsets.
    t = RobotTable(
        name="rp",
        convention="dh",
        joints=(
            Joint("j1", a=0.1, alpha=np.pi / 2, d=0.2, theta_offset=np.pi / 2),
            Joint("j2", a=0.0, alpha=0.0, d=0.05, type="prismatic", lower=0.0, upper=0.3),
        ),
    )
    r = Robot(t)
    T = r.fk([0.0, 0.1])
    # j1: RotZ(90°) TransZ(0.2) TransX(0.1) RotX(90°): origin at (0, 0.1, 0.2), z1 = world -y... check numerically.
    ref = t.fk_reference([0.0, 0.1])
    assert np.allclose(T, ref)
    # Prismatic motion moves the flange along the j2 axis by exactly dq.
    T2 = r.fk([0.0, 0.25])
    axis = ref[:3, 2]
    assert np.allclose(T2[:3, 3] - T[:3, 3], 0.15 * axis, atol=1e-12)
    # Jacobian: prismatic column is [axis; 0], revolute column matches finite differences.
    J = r.jacobian([0.3, 0.1])
    assert np.allclose(J[:3, 1], r.fk([0.3, 0.1])[:3, 2], atol=1e-12) and np.allclose(J[3:, 1], 0)
    eps = 1e-7
    dp = (r.fk([0.3 + eps, 0.1])[:3, 3] - r.fk([0.3 - eps, 0.1])[:3, 3]) / (2 * eps)
    assert np.allclose(J[:3, 0], dp, atol=1e-6)
    with pytest.raises(InputError, match=r"j2 = 400 mm is outside its limits \[0, 300\] mm"):
        r.fk([0.0, 0.4])
    assert np.isfinite(r.fk([0.0, 0.4], check_limits=False)).all()


def test_jacobian_against_finite_differences(rng):
    r = load_robot("ur5e")
    q = r.random_configurations(1, rng)[0]
    J = r.jacobian(q)
    eps = 1e-7
    for k in range(r.n_joints):
        dq = np.zeros(r.n_joints)
        dq[k] = eps
        Tp, Tm = r.fk(q + dq), r.fk(q - dq)
        assert np.allclose(J[:3, k], (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), atol=1e-6)
        dR = Tp[:3, :3] @ Tm[:3, :3].T
        assert np.allclose(J[3:, k], g.rotvec_from_matrix(dR) / (2 * eps), atol=1e-6)


def test_limits_error_names_joint():
    with pytest.raises(InputError, match=r"joint4 = 0 deg is outside its limits"):
        load_robot("panda").fk(np.zeros(7))
    with pytest.raises(InputError, match="has 7 joints, got 6"):
        load_robot("panda").fk(np.zeros(6))


def test_tool_frame(tmp_path):
    p = tmp_path / "arm.yaml"
    p.write_text(
        "kind: robot\nname: arm\nconvention: mdh\nlength_unit: mm\nangle_unit: deg\nsource: test\n"
        "joints:\n  - {name: j1, a: 0, alpha: 0, d: 100, theta_offset: 0}\n"
        "tool: {translation: [0, 0, 50], rpy: [0, 0, 90]}\n"
    )
    r = load_robot(p)
    T = r.fk([np.pi / 2], frame="tool")
    assert np.allclose(T[:3, 3], [0, 0, 0.15])
    assert np.allclose(T[:3, :3], g.matrix_from_rotvec([0, 0, np.pi]), atol=1e-12)
    with pytest.raises(InputError, match="no tool transform"):
        load_robot("rm65b").fk(np.zeros(6), frame="tool")


def test_yaml_round_trip(tmp_path, rng):
    from calibkit.io import write_yaml

    for name in ("panda", "ur5"):
        t = load_robot(name).table
        for lu, au in (("m", "rad"), ("mm", "deg")):
            p = tmp_path / f"{name}_{lu}.yaml"
            write_yaml(p, t.to_dict(length_unit=lu, angle_unit=au))
            back = load_robot_table(p)
            Q = Robot(t).random_configurations(20, rng)
            assert np.abs(Robot(back).fk_many(Q) - Robot(t).fk_many(Q)).max() < 1e-12
            assert [j.lower for j in back.joints] == pytest.approx([j.lower for j in t.joints])


def test_csv_table(tmp_path):
    p = tmp_path / "rm65.csv"
    p.write_text(
        "# convention: mdh\n# name: rm65_csv\n# source: Realman\n"
        "name,a_mm,alpha_deg,d_mm,theta_offset_deg,type,lower,upper\n"
        "joint1,0,0,240.5,0,revolute,-178,178\n"
        "joint2,0,90,0,90,revolute,,\n"
        "joint3,256,0,0,90,revolute,,\n"
        "joint4,0,90,210,0,revolute,,\n"
        "joint5,0,-90,0,0,revolute,,\n"
        "joint6,0,90,144,0,revolute,,\n"
    )
    t = load_robot_table(p)
    assert t.name == "rm65_csv" and t.convention == "mdh"
    assert t.joints[0].upper == pytest.approx(np.deg2rad(178))
    assert np.allclose(Robot(t).fk(np.zeros(6)), load_robot("rm65b").fk(np.zeros(6)), atol=1e-12)


@pytest.mark.parametrize(
    "text,match",
    [
        ("name,a_mm,alpha_deg,theta_offset_deg\nj1,0,0,0\n", r"missing column\(s\) d_<unit>"),
        ("name,a,alpha_deg,d_mm,theta_offset_deg\nj1,0,0,0,0\n", "do not declare a unit"),
        (
            "name,a_mm,alpha_deg,d_mm,theta_offset_deg\nj1,0,0,x,0\n",
            r"line 3, column d_mm: 'x' is not a number",
        ),
        ("name,a_mm,alpha_mm,d_mm,theta_offset_deg\nj1,0,0,0,0\n", "not a angle unit"),
    ],
)
def test_bad_csv_tables(tmp_path, text, match):
    p = tmp_path / "t.csv"
    p.write_text("# convention: dh\n" + text)
    with pytest.raises(InputError, match=match):
        load_robot_table(p)


@pytest.mark.parametrize(
    "body,match",
    [
        (
            "convention: dh\nlength_unit: mm\nangle_unit: deg\njoints:\n  - {name: j1, a: 0, alpha: 0}\n",
            r"joint 1 \(j1\): missing d",
        ),
        (
            "convention: xyz\nlength_unit: mm\nangle_unit: deg\njoints:\n  - {a: 0, alpha: 0, d: 1}\n",
            "unknown or missing convention 'xyz'",
        ),
        (
            "convention: dh\nangle_unit: deg\njoints:\n  - {a: 0, alpha: 0, d: 1}\n",
            "declare the units",
        ),
        (
            "convention: dh\nlength_unit: mm\nangle_unit: deg\njoints:\n  - {name: j1, a: 0, alpha: 0, d: 1, type: screw}\n",
            r"joint 1 \(j1\): unknown joint type 'screw'",
        ),
        (
            "convention: dh\nlength_unit: mm\nangle_unit: deg\njoints:\n  - {name: j1, a: 0, alpha: ninety, d: 1}\n",
            r"j1\)\.alpha: 'ninety' is not a number",
        ),
        (
            "convention: dh\nlength_unit: mm\nangle_unit: deg\njoints:\n  - {name: j1, a: 0, alpha: 0, d: 1, limits: [10, -10]}\n",
            "lower limit is above",
        ),
        ("convention: dh\nlength_unit: mm\nangle_unit: deg\njoints: []\n", "non-empty list"),
    ],
)
def test_bad_yaml_tables(tmp_path, body, match):
    p = tmp_path / "t.yaml"
    p.write_text("kind: robot\n" + body)
    with pytest.raises(InputError, match=match):
        load_robot_table(p)


def test_unit_mismatch_warns(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text(
        "kind: robot\nconvention: mdh\nlength_unit: m\nangle_unit: deg\njoints:\n  - {a: 0, alpha: 0, d: 240.5}\n"
    )
    with pytest.warns(CalibkitWarning, match="are the values millimetres"):
        load_robot_table(p)


def test_joints_csv(tmp_path):
    p = tmp_path / "j.csv"
    p.write_text("id,q1_deg,q2_deg\na,90,0\nb,0,45\n")
    log = read_joints_csv(p, n_joints=2)
    assert log.ids == ("a", "b") and np.allclose(log.q, np.deg2rad([[90, 0], [0, 45]]))
    p.write_text("q1,q2\n1,2\n")
    with pytest.raises(InputError, match="does not state its unit"):
        read_joints_csv(p)
    p.write_text("q1_rad,q3_rad\n1,2\n")
    with pytest.raises(InputError, match="without gaps"):
        read_joints_csv(p)


# ----------------------------------------------------------------- URDF comparison


def test_urdf_ur5_shared(shared_datasets, rng):
    c = compare_with_urdf(
        load_robot("ur5"),
        shared_datasets / "robot_kinematics" / "ur5" / "ur5_robot.urdf",
        n=200,
        rng=rng,
    )
    assert c.passed(position_tol_m=1e-6, rotation_tol_rad=1e-6)
    # SOURCE.md: the URDF base is rotated 180° about z from the DH base; tool0 is the flange.
    assert np.allclose(
        c.T_urdfbase_base,
        g.make_transform(g.matrix_from_rotvec([0, 0, np.pi]), [0, 0, 0]),
        atol=1e-9,
    )
    assert np.allclose(c.T_ee_tip, np.eye(4), atol=1e-9)


def test_urdf_panda_shared(shared_datasets, rng):
    c = compare_with_urdf(
        load_robot("panda"),
        shared_datasets / "robot_kinematics" / "franka_panda" / "panda.urdf",
        n=200,
        rng=rng,
    )
    assert c.tip_link == "panda_link8"
    assert c.passed(position_tol_m=1e-6, rotation_tol_rad=1e-6)
    assert np.allclose(c.T_urdfbase_base, np.eye(4), atol=1e-9)


def test_urdf_example_robot_data(rng):
    root = _erd_robots()
    if root is None:
        pytest.skip("example-robot-data is not installed")
    for name, rel, tip in (
        ("panda", "panda_description/urdf/panda.urdf", None),
        ("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
    ):
        c = compare_with_urdf(load_robot(name), root / rel, tip_link=tip, n=200, rng=rng)
        assert c.max_position_error_m <= 1e-6 and c.max_rotation_error_rad <= 1e-6, name


def test_urdf_ee_link_offset_estimated(shared_datasets, rng):
    # ee_link = flange * [[0,-1,0],[0,0,-1],[1,0,0]] (SOURCE.md): the offset is found, residual stays tiny.
    c = compare_with_urdf(
        load_robot("ur5"),
        shared_datasets / "robot_kinematics" / "ur5" / "ur5_robot.urdf",
        tip_link="ee_link",
        n=100,
        rng=rng,
    )
    assert c.passed()
    assert np.allclose(c.T_ee_tip[:3, :3], [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-9)


def test_urdf_wrong_robot_fails(shared_datasets, rng):
    c = compare_with_urdf(
        load_robot("ur5e"),
        shared_datasets / "robot_kinematics" / "ur5" / "ur5_robot.urdf",
        n=100,
        rng=rng,
    )
    assert not c.passed() and c.max_position_error_m > 1e-3
    with pytest.raises(InputError, match="has 7 joints"):
        compare_with_urdf(
            load_robot("ur5"),
            shared_datasets / "robot_kinematics" / "franka_panda" / "panda.urdf",
            rng=rng,
        )


# ----------------------------------------------------------------- CLI


def test_cli_fk_and_joint_log(tmp_path):
    code, out, err = run_cli("fk", "--robot", "rm65b", "--joints", "0,0,0,0,0,0", "--deg")
    assert code == 0, err
    assert "translation_mm: 0.000, 0.000, 850.500" in out
    code, out, _ = run_cli("fk", "--robot", "rm65b", "--joints", "0,0,0,0,0,0", "--quat")
    vals = [float(v) for v in out.splitlines()[1].split(",")]
    assert np.allclose(vals[:3], [0, 0, 0.8505], atol=1e-12) and np.allclose(
        np.abs(vals[3:]), [0, 0, 1, 0], atol=1e-12
    )
    j = tmp_path / "joints.csv"
    j.write_text(
        "id,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\ns1,0,0,0,0,0,0\ns2,10,20,30,40,50,60\n"
    )
    code, _, err = run_cli(
        "fk", "--robot", "rm65b", "--joints-csv", str(j), "-o", str(tmp_path / "poses.csv")
    )
    assert code == 0, err
    from calibkit.io import read_poses_csv

    poses = read_poses_csv(tmp_path / "poses.csv")
    assert poses.ids == ("s1", "s2")
    assert np.allclose(
        poses.T[1], load_robot("rm65b").fk(np.deg2rad([10, 20, 30, 40, 50, 60])), atol=1e-10
    )


@pytest.mark.parametrize(
    "args,needle",
    [
        (["fk", "--robot", "rm65b", "--joints", "0,0,0"], "has 6 joints, got 3"),
        (["fk", "--robot", "kuka", "--joints", "0"], "unknown robot 'kuka'"),
        (
            ["fk", "--robot", "panda", "--joints", "0,0,0,0,0,0,0"],
            "joint4 = 0 deg is outside its limits",
        ),
        (["fk", "--robot", "rm65b", "--joints", "a,b"], "expected comma-separated numbers"),
    ],
)
def test_cli_fk_errors(args, needle):
    code, _, err = run_cli(*args)
    assert (
        code == 2
        and err.startswith("calibkit: error:")
        and needle in err
        and len(err.strip().splitlines()) == 1
    )


def test_cli_joint_log_out_of_limits_no_output(tmp_path):
    j = tmp_path / "joints.csv"
    j.write_text(
        "q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,q7_deg\n0,0,0,-90,0,90,0\n0,0,0,0,0,0,0\n"
    )
    code, _, err = run_cli(
        "fk", "--robot", "panda", "--joints-csv", str(j), "-o", str(tmp_path / "p.csv")
    )
    assert code == 2 and "row 2: joint4" in err
    assert not (tmp_path / "p.csv").exists()


def test_cli_robot_commands(tmp_path, shared_datasets):
    code, out, _ = run_cli("robot", "show", "rm65b")
    assert code == 0 and "240.5000" in out and "source:" in out
    code, out, _ = run_cli(
        "robot",
        "check",
        "ur5",
        "--urdf",
        str(shared_datasets / "robot_kinematics" / "ur5" / "ur5_robot.urdf"),
    )
    assert code == 0 and "check: PASS" in out and "-180.0000 deg" in out
    code, out, _ = run_cli(
        "robot",
        "check",
        "ur5e",
        "--urdf",
        str(shared_datasets / "robot_kinematics" / "ur5" / "ur5_robot.urdf"),
    )
    assert code == 3 and "check: FAIL" in out
    code, _, err = run_cli(
        "robot",
        "convert",
        "ur5",
        str(tmp_path / "ur5_mdh.yaml"),
        "--to",
        "mdh",
        "--unit",
        "mm",
        "--angle-unit",
        "deg",
    )
    assert code == 0, err
    t = load_robot_table(tmp_path / "ur5_mdh.yaml")
    assert t.convention == "mdh"
    q = np.array([0.1, -1.2, 1.3, -0.4, 0.5, 0.6])
    assert np.allclose(Robot(t).fk(q), load_robot("ur5").fk(q), atol=1e-12)
    code, out, _ = run_cli("inspect", str(tmp_path / "ur5_mdh.yaml"))
    assert code == 0 and "flange at zero joint values" in out
