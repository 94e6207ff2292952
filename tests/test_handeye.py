"""Hand-eye: every solver against synthetic truth, diagnostics, consensus outliers, verification, CLI."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli

from calibkit.errors import DegenerateError
from calibkit.geometry import make_transform, matrix_from_rotvec, transform_distance
from calibkit.handeye import METHODS, Station, calibrate_handeye, diagnose_motions
from calibkit.io import read_yaml
from calibkit.synthetic import HANDEYE_REGIMES, synth_handeye_stations

SETUPS = ["eye-in-hand", "eye-to-hand"]


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("method", [m for m in METHODS if m != "refine"])
def test_noise_free_exact(setup, method):
    st, truth = synth_handeye_stations(setup, 12, np.random.default_rng(1))
    res = calibrate_handeye(st, setup=setup, method=method, verify=False)
    mm, deg = transform_distance(res.X, truth["X"])
    assert mm < 1e-6 and deg < 1e-6
    mm, deg = transform_distance(res.Z, truth["Z"])
    assert mm < 1e-6 and deg < 1e-6


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("regime", sorted(HANDEYE_REGIMES))
def test_noisy_recovery_within_reported_sigma(setup, regime):
    nz = HANDEYE_REGIMES[regime]
    st, truth = synth_handeye_stations(
        setup, 20, np.random.default_rng(7), robot_noise=nz["robot"], camera_noise=nz["camera"]
    )
    res = calibrate_handeye(st, setup=setup)
    err_t = 1000 * (res.X[:3, 3] - truth["X"][:3, 3])
    assert np.all(np.abs(err_t) < 4 * np.array(res.std_translation_mm)), (
        err_t,
        res.std_translation_mm,
    )
    _, deg = transform_distance(res.X, truth["X"])
    assert deg < 4 * np.linalg.norm(res.std_rotation_deg)
    # Residual noise comes back: camera translation noise estimate near the injected level.
    total = np.hypot(nz["robot"][1], nz["camera"][1])
    est = np.hypot(res.noise["sigma_robot_trans_mm"], res.noise["sigma_camera_trans_mm"])
    assert 0.5 * total < est < 2.0 * total
    assert res.verification["position_mm"]["median"] < 6 * total


def test_corrupted_stations_found_and_excluded():
    nz = HANDEYE_REGIMES["camera-noise"]
    rng = np.random.default_rng(3)
    st, truth = synth_handeye_stations(
        "eye-in-hand", 15, rng, robot_noise=nz["robot"], camera_noise=nz["camera"]
    )
    clean = calibrate_handeye(st, setup="eye-in-hand", verify=False)
    bad = list(st)
    for k in (2, 9):
        s = bad[k]
        D = make_transform(
            matrix_from_rotvec(np.radians(5) * np.array([0.6, 0.0, 0.8])), [0.012, -0.011, 0.012]
        )
        bad[k] = Station(s.id, s.T_base_ee @ D, s.T_cam_target)
    res = calibrate_handeye(bad, setup="eye-in-hand", verify=False)
    assert sorted(e["id"] for e in res.excluded) == ["st02", "st09"]
    e_clean = transform_distance(clean.X, truth["X"])[0]
    e_bad = transform_distance(res.X, truth["X"])[0]
    assert e_bad <= 1.5 * e_clean + 0.3


def test_pure_translation_degenerate():
    R = matrix_from_rotvec([0.1, 0.2, 0.3])
    st = [
        Station(
            f"s{k}",
            make_transform(R, [0.1 * k, 0.05 * k**2, 0.02]),
            make_transform(np.eye(3), [0.01 * k, 0, 0.5]),
        )
        for k in range(5)
    ]
    with pytest.raises(DegenerateError, match="pure translation"):
        calibrate_handeye(st, setup="eye-in-hand")


def test_rotations_about_one_axis_degenerate():
    st = []
    for k in range(6):
        Rz = matrix_from_rotvec([0, 0, 0.4 * k])
        st.append(
            Station(
                f"s{k}",
                make_transform(Rz, [0.3, 0.1 * k, 0.2]),
                make_transform(Rz.T, [0.0, 0.0, 0.5]),
            )
        )
    with pytest.raises(DegenerateError, match="all relative rotations are about one axis"):
        calibrate_handeye(st, setup="eye-in-hand")


def test_too_few_stations_names_them():
    st, _ = synth_handeye_stations("eye-in-hand", 2, np.random.default_rng(0))
    with pytest.raises(DegenerateError, match=r"at least 3 stations, got 2 \(st00, st01\)"):
        calibrate_handeye(st, setup="eye-in-hand")


def test_diagnostics_warn_on_small_rotations():
    st, _ = synth_handeye_stations("eye-in-hand", 10, np.random.default_rng(0), tilt_deg=(1.0, 5.0))
    d = diagnose_motions("eye-in-hand", st)
    assert d.condition > 1 and d.to_dict()["n_stations"] == 10


def test_result_file_layout():
    st, _ = synth_handeye_stations(
        "eye-to-hand", 10, np.random.default_rng(2), camera_noise=(0.1, 0.5)
    )
    d = calibrate_handeye(st, setup="eye-to-hand").to_dict()
    assert d["kind"] == "handeye" and "T_base_cam" in d and "T_ee_target" in d
    assert d["T_base_cam"]["parent_frame"] == "base" and d["T_base_cam"]["child_frame"] == "cam"
    q = np.array(d["T_base_cam"]["quaternion_xyzw"])
    assert abs(np.linalg.norm(q) - 1) < 1e-12 and len(d["stations"]) == 10


def test_cli_end_to_end_and_corruption(tmp_path):
    code, out, err = run_cli(
        "--quiet",
        "synth",
        "handeye",
        "--setup",
        "eye-in-hand",
        "--out",
        str(tmp_path / "d"),
        "--stations",
        "15",
        "--corrupt",
        "2",
        "--seed",
        "4",
    )
    assert code == 0, err
    code, out, err = run_cli(
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        str(tmp_path / "d" / "robot_poses.csv"),
        "--target-poses",
        str(tmp_path / "d" / "target_poses.csv"),
        "-o",
        str(tmp_path / "he.yaml"),
    )
    assert code == 0, err
    truth = read_yaml(tmp_path / "d" / "truth.yaml")
    doc = read_yaml(tmp_path / "he.yaml")
    assert sorted(e["id"] for e in doc["excluded_stations"]) == sorted(truth["corrupted_stations"])
    mm, deg = transform_distance(np.array(doc["T_ee_cam"]["matrix"]), np.array(truth["T_ee_cam"]))
    assert mm < 3.0 and deg < 0.3
    assert "leave-one-out" in out


def test_cli_bad_inputs(tmp_path):
    run_cli(
        "--quiet",
        "synth",
        "handeye",
        "--setup",
        "eye-in-hand",
        "--out",
        str(tmp_path / "d"),
        "--stations",
        "6",
    )
    robot = tmp_path / "d" / "robot_poses.csv"
    target = tmp_path / "d" / "target_poses.csv"
    lines = target.read_text().splitlines()
    (tmp_path / "t_extra.csv").write_text(
        "\n".join([*lines, lines[1].replace("st00", "st99")]) + "\n"
    )
    code, _, err = run_cli(
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        str(robot),
        "--target-poses",
        str(tmp_path / "t_extra.csv"),
        "-o",
        str(tmp_path / "o.yaml"),
    )
    assert code == 2 and "st99 have no robot pose" in err and not (tmp_path / "o.yaml").exists()
    (tmp_path / "t_noid.csv").write_text(
        "\n".join(",".join(l.split(",")[1:]) for l in lines[:4]) + "\n"
    )
    code, _, err = run_cli(
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        str(robot),
        "--target-poses",
        str(tmp_path / "t_noid.csv"),
        "-o",
        str(tmp_path / "o.yaml"),
    )
    assert code == 2 and "no id column" in err
    (tmp_path / "t3.csv").write_text("\n".join(lines[:3]) + "\n")
    code, _, err = run_cli(
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        str(robot),
        "--target-poses",
        str(tmp_path / "t3.csv"),
        "-o",
        str(tmp_path / "o.yaml"),
    )
    assert code == 2 and "at least 3 stations, got 2" in err
    bad = robot.read_text().splitlines()
    cells = bad[2].split(",")
    cells[-1] = "3.0"
    bad[2] = ",".join(cells)
    (tmp_path / "r_bad.csv").write_text("\n".join(bad) + "\n")
    code, _, err = run_cli(
        "handeye",
        "--setup",
        "eye-in-hand",
        "--robot-poses",
        str(tmp_path / "r_bad.csv"),
        "--target-poses",
        str(target),
        "-o",
        str(tmp_path / "o.yaml"),
    )
    assert code == 2 and "line 3: quaternion is not unit" in err


@pytest.mark.parametrize("setup", SETUPS)
def test_reprojection_refinement_beats_pose_solvers_under_corner_noise(setup):
    """Precise arm, corner noise 0.5 px: refining on the corners beats every pose-based solver."""
    from calibkit.camera import CameraModel
    from calibkit.synthetic import synth_handeye_corners
    from calibkit.targets import TargetSpec

    cam = CameraModel(
        K=np.array([[910.0, 0, 643.2], [0, 908.5, 358.9], [0, 0, 1]]),
        dist=[-0.12, 0.09, 4e-4, -3e-4, -0.02],
        model="plumb_bob",
        width=1280,
        height=720,
    )
    spec = TargetSpec(type="checkerboard", inner_corners=(9, 6), square_size_m=0.025)
    e_ref, e_park = [], []
    for seed in range(4):
        st, corners, truth = synth_handeye_corners(
            setup,
            15,
            np.random.default_rng(seed),
            cam,
            spec,
            robot_noise=(0.005, 0.05),
            pixel_noise=0.5,
        )
        res = calibrate_handeye(
            st, setup=setup, corners=corners, camera=cam, verify=False, reject_outliers=False
        )
        assert res.method == "refine"
        assert res.noise["sigma_corner_px"] == pytest.approx(
            0.5, rel=0.15
        )  # injected noise comes back
        e_ref.append(transform_distance(res.X, truth["X"])[0])
        e_park.append(
            transform_distance(
                calibrate_handeye(st, setup=setup, method="park", verify=False).X, truth["X"]
            )[0]
        )
    assert np.median(e_ref) < 0.6 * np.median(e_park)


def test_cli_report_and_rerun(tmp_path):
    run_cli(
        "--quiet",
        "synth",
        "handeye",
        "--setup",
        "eye-to-hand",
        "--out",
        str(tmp_path / "d"),
        "--stations",
        "10",
    )
    args = [
        "handeye",
        "--setup",
        "eye-to-hand",
        "--robot-poses",
        str(tmp_path / "d" / "robot_poses.csv"),
        "--target-poses",
        str(tmp_path / "d" / "target_poses.csv"),
        "-o",
        str(tmp_path / "he.yaml"),
    ]
    code, _, err = run_cli(
        "--quiet", *args, "--report", str(tmp_path / "rep"), "--rerun", str(tmp_path / "he.rrd")
    )
    assert code == 0, err
    for f in ("report.md", "report.html", "residuals.png", "verification.png", "stations.csv"):
        assert (tmp_path / "rep" / f).is_file()
    assert (tmp_path / "he.rrd").stat().st_size > 1000
    code, _, err = run_cli(
        *args[:-1], str(tmp_path / "he2.yaml"), "--rerun", str(tmp_path / "he.txt")
    )
    assert code == 2 and "end in .rrd" in err and not (tmp_path / "he2.yaml").exists()
    code, out, _ = run_cli("inspect", str(tmp_path / "he.yaml"))
    assert code == 0 and "T_base_cam: translation" in out


def test_corrupted_stations_are_found_by_the_residual_consensus() -> None:
    """1–3 of 15 stations with a wrong robot pose (2–5°, 10–30 mm, random) among stations
    with 0.3° / 2 mm noise: every corrupted station is excluded, with its residual in σ,
    and X stays close to the clean solution (benchmarks/handeye_corrupted.py: 100 sets,
    ratio 1.02 in translation)."""
    from calibkit.geometry import make_transform, matrix_from_rotvec, transform_distance
    from calibkit.handeye import Station, calibrate_handeye
    from calibkit.synthetic import synth_handeye_stations

    rng = np.random.default_rng(4242)
    ratios = []
    for _ in range(10):
        setup = str(rng.choice(["eye-in-hand", "eye-to-hand"]))
        clean, truth = synth_handeye_stations(
            setup, 15, rng, robot_noise=(0.2, 1.4), camera_noise=(0.2, 1.4)
        )
        bad = rng.choice(15, size=int(rng.integers(1, 4)), replace=False)
        dirty = list(clean)
        for i in bad:
            ax, d = rng.normal(size=3), rng.normal(size=3)
            D = make_transform(matrix_from_rotvec(np.radians(rng.uniform(2, 5)) * ax / np.linalg.norm(ax)),
                               1e-3 * rng.uniform(10, 30) * d / np.linalg.norm(d))  # fmt: skip
            dirty[i] = Station(dirty[i].id, dirty[i].T_base_ee @ D, dirty[i].T_cam_target)
        rc = calibrate_handeye(clean, setup=setup, verify=False)
        rd = calibrate_handeye(dirty, setup=setup, verify=False)
        excluded = {e.id for e in rd.excluded}
        assert {clean[i].id for i in bad} <= excluded
        assert all("consensus" in e.reason for e in rd.excluded)
        (tc,), _ = transform_distance(rc.X[None], truth["X"][None])
        (td,), _ = transform_distance(rd.X[None], truth["X"][None])
        ratios.append(td / tc)
    assert np.median(ratios) < 1.3


def test_chi2_quantile_of_the_residual_consensus() -> None:
    from scipy.stats import chi2

    from calibkit.handeye import _chi2_6_quantile

    for p in (0.5, 0.9, 0.999, 0.9999):
        assert _chi2_6_quantile(p) == pytest.approx(chi2.ppf(p, 6), rel=1e-12)


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_leave_one_out_update_matches_the_refit(setup: str) -> None:
    """The linearised leave-one-out (one Newton step on the reduced system from the full
    solution) lands where a refit without the station at the same noise levels does:
    within a tenth of how far the station moves the solution."""
    from calibkit.handeye import _Azb, _azb_left_out, _solve
    from calibkit.synthetic import synth_handeye_stations

    rng = np.random.default_rng(31)
    st, _ = synth_handeye_stations(setup, 15, rng, robot_noise=(0.2, 1.5), camera_noise=(0.2, 1.5))
    X, _, info = _solve(setup, st, "azb")
    prob, g, d, sig, *_ = info["_azb"]
    for k in (0, 7, 14):
        Xl, _ = _azb_left_out(info, k)
        keep = np.arange(len(st)) != k
        sub = _Azb(setup, prob.T[keep], prob.N[keep], prob.X0, prob.Z0)
        Xr, _ = sub.XZ(sub.solve(g, d[keep], sig)[0])
        lin_mm, lin_deg = transform_distance(Xl, Xr)
        move_mm, move_deg = transform_distance(X, Xr)
        assert lin_mm < 0.1 * move_mm + 0.005 and lin_deg < 0.1 * move_deg + 0.0005, (
            k,
            lin_mm,
            move_mm,
            lin_deg,
            move_deg,
        )


@pytest.mark.parametrize("method", ["tsai", "lsq", "cv-tsai", "park"])
def test_every_method_reports_a_sigma(method: str) -> None:
    """Methods without a covariance get the jackknife σ of their leave-one-out solutions,
    of the size of their actual error (known truth), and say where it comes from."""
    rng = np.random.default_rng(41)
    errs, sig = [], []
    for k in range(6):
        setup = ("eye-in-hand", "eye-to-hand")[k % 2]
        st, truth = synth_handeye_stations(
            setup, 15, rng, robot_noise=(0.15, 1.0), camera_noise=(0.15, 1.0)
        )
        r = calibrate_handeye(st, setup=setup, method=method)
        assert r.std_source == "jackknife" and r.std_translation_mm is not None
        assert r.std_validated_translation_mm == r.std_translation_mm
        errs.append(1000 * (r.camera_pose.T[:3, 3] - truth["X"][:3, 3]))
        sig.append(r.std_translation_mm)
    z = np.abs(np.concatenate(errs)) / np.concatenate(sig)
    assert 0.4 < float(np.sqrt(np.mean(z**2))) < 2.0, z


def test_default_sigma_validated_not_below_formal() -> None:
    rng = np.random.default_rng(42)
    st, _ = synth_handeye_stations(
        "eye-in-hand", 15, rng, robot_noise=(0.15, 1.0), camera_noise=(0.15, 1.0)
    )
    r = calibrate_handeye(st, setup="eye-in-hand")
    assert r.std_source == "covariance"
    assert all(
        v >= f for v, f in zip(r.std_validated_translation_mm, r.std_translation_mm, strict=True)
    )
    assert all(
        v >= f for v, f in zip(r.std_validated_rotation_deg, r.std_rotation_deg, strict=True)
    )


def test_sigma_honest_on_an_arm_with_kinematic_errors():
    """Systematic error beyond the formal noise: an arm whose table is off (typical: joint
    offsets 0.1-0.5°, lengths 0.2-1 mm), hand-eye on its nominal FK. Against the best X
    for that arm (fitted on 300 noiseless stations of it), |error| / σ is honest. (Against
    the physical mount X is off by 2-6σ, mostly about the flange axis: the last joint's
    offset is absorbed by X and no resampling of the stations can see it; calibkit robot
    calibrate identifies the table.)"""
    from calibkit.geometry import rotvec_from_matrix
    from calibkit.kinematics import load_robot
    from calibkit.synthetic.kinematic import synth_kinematic_stations

    rob = load_robot("ur5e")
    z = []
    for seed in range(4):
        d = synth_kinematic_stations(rob, 20, np.random.default_rng(seed), level="typical")
        big = synth_kinematic_stations(rob, 300, np.random.default_rng(seed), level="typical",
                                       board_noise=(0.0, 0.0), encoder_noise_deg=0.0)  # fmt: skip
        Tb = rob.fk_many(big["Q"])
        best = calibrate_handeye(
            [Station(f"b{i}", Tb[i], big["N"][i]) for i in range(len(Tb))], setup="eye-in-hand",
            verify=False, reject_outliers=False, max_residual=None,
        ).camera_pose.T  # fmt: skip
        T = rob.fk_many(d["Q"])
        res = calibrate_handeye([Station(f"s{i:02d}", T[i], d["N"][i]) for i in range(len(T))],
                                setup="eye-in-hand")  # fmt: skip
        X = res.camera_pose.T
        e = np.r_[
            1000 * (X[:3, 3] - best[:3, 3]),
            np.degrees(rotvec_from_matrix(best[:3, :3].T @ X[:3, :3])),
        ]
        z.append(e / np.r_[res.std_validated_translation_mm, res.std_validated_rotation_deg])
    z = np.abs(np.array(z))
    assert 0.4 < np.sqrt(np.mean(z**2)) < 1.8 and z.max() < 4.0, z


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_88_poorly_conditioned_stations(setup):
    """Stand-in for the public robot-world set: 88 stations whose board tilts are 3-15°
    only (rotation axes near one direction), noise 0.3° / 2 mm split between robot and
    board. The default solve stays within its validated 3σ of the truth."""
    from calibkit.geometry import rotvec_from_matrix
    from calibkit.synthetic import synth_handeye_stations

    rng = np.random.default_rng(88 if setup == "eye-in-hand" else 89)
    share = rng.uniform(0.2, 0.8)
    st, truth = synth_handeye_stations(
        setup, 88, rng, tilt_deg=(3.0, 15.0),
        robot_noise=(0.3 * share, 2.0 * share), camera_noise=(0.3 * (1 - share), 2.0 * (1 - share)),
    )  # fmt: skip
    res = calibrate_handeye(st, setup=setup)
    X, Xt = res.camera_pose.T, truth["X"]
    e = np.r_[
        1000 * (X[:3, 3] - Xt[:3, 3]), np.degrees(rotvec_from_matrix(Xt[:3, :3].T @ X[:3, :3]))
    ]
    v = np.r_[res.std_validated_translation_mm, res.std_validated_rotation_deg]
    assert np.all(np.abs(e) < 3.5 * v), (e, v)
    assert np.all(v[:3] < 5.0)  # mm: poorly conditioned, but 88 stations still pin it down


def test_many_stations_use_a_subset_of_pairs():
    """Beyond 250 stations the closed forms and screens take a fixed subset of the station
    pairs (memory and time stay bounded); the solution is as accurate as the noise allows."""
    from calibkit import handeye

    n = 400
    i, j = handeye._pairs(n)
    assert len(i) == handeye.MAX_PAIRS < n * (n - 1) // 2 and np.all(i < j)
    assert np.array_equal(handeye._pairs(n)[1], j)  # deterministic
    assert np.bincount(np.r_[i, j], minlength=n).min() > 100  # every station in many pairs
    st, truth = synth_handeye_stations("eye-to-hand", n, np.random.default_rng(4),
                                       robot_noise=(0.05, 0.3), camera_noise=(0.05, 0.3))  # fmt: skip
    res = calibrate_handeye(st, setup="eye-to-hand", verify=False)
    err_mm = 1000 * np.abs(res.camera_pose.T[:3, 3] - truth["X"][:3, 3])
    assert np.all(err_mm < 4 * np.array(res.std_translation_mm)), (err_mm, res.std_translation_mm)
