"""The CLI as parse → one library call → render: the defects found while restructuring,
options anywhere, old flag names, scoped global state, re-entrant kinematics."""

from __future__ import annotations

import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, assert_one_line_error, run_cli

from calibkit.errors import InputError


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("scene") / "s"
    code, _, err = run_cli(
        "synth", "scene", "--out", str(d), "--frames", "2", "--eye-in-hand", "--seed", "3"
    )
    assert code == 0, err
    return d


def test_localize_empty_label_folder_is_an_error_and_writes_nothing(
    scene: Path, tmp_path: Path
) -> None:
    empty = tmp_path / "labels"
    empty.mkdir()
    out, rrd = tmp_path / "p.csv", tmp_path / "p.rrd"
    code, _, err = run_cli("localize", "--camera", str(scene / "camera.yaml"), "--depth", str(scene / "depth"),
                           "--boxes", str(empty), "-o", str(out), "--rerun", str(rrd))  # fmt: skip
    assert_one_line_error(code, err, "no YOLO label files")
    assert not out.exists() and not rrd.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["labels"]  # no temporaries either


def test_localize_outputs_are_written_together(scene: Path, tmp_path: Path) -> None:
    out, rrd = tmp_path / "p.csv", tmp_path / "p.rrd"
    code, stdout, err = run_cli("localize", "--camera", str(scene / "camera.yaml"), "--depth", str(scene / "depth"),
                                "--boxes", str(scene / "labels"), "-o", str(out), "--rerun", str(rrd),
                                "--method", "centre", "--depth-scale", "0.001")  # fmt: skip
    assert code == 0, err
    assert out.stat().st_size > 0 and rrd.stat().st_size > 0
    assert "located" in stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv", "p.rrd"]


def test_evaluate_on_a_stream_uses_the_detector_and_refuses_other_truths(tmp_path: Path) -> None:
    d = tmp_path / "v"
    code, _, err = run_cli("synth", "scene", "--out", str(d), "--vibration", "moderate", "--duration-s", "1",
                           "--objects", "2", "--seed", "4")  # fmt: skip
    assert code == 0, err
    code, _, err = run_cli(
        "evaluate", str(d), "--method", "sphere", "--truth", "surface", "-o", str(tmp_path / "r")
    )
    assert_one_line_error(code, err, "centres as truth only", "surface")
    assert not (tmp_path / "r").exists()
    code, out, err = run_cli("evaluate", str(d), "--method", "median", "--detector", "color",
                             "--truth", "center", "-o", str(tmp_path / "c"))  # fmt: skip
    assert code == 0, err
    assert "median / kalman" in out
    import csv

    with open(tmp_path / "c" / "metrics.csv", newline="") as fh:
        stages = {r["stage"] for r in csv.DictReader(fh)}
    assert {"raw", "window", "imu-window", "kalman"} <= stages


def test_handeye_images_pass_jobs_and_progress_to_detection(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import calibkit.handeye as he

    seen = {}

    def fake(images, camera, target, *, jobs=None, progress=None):
        seen.update(jobs=jobs, progress=progress, n=len(images))
        raise InputError("stop here")

    (tmp_path / "imgs").mkdir()
    for i in range(3):
        (tmp_path / "imgs" / f"st{i}.png").write_bytes(b"")
    poses = tmp_path / "r.csv"
    poses.write_text("id,x_m,y_m,z_m,qx,qy,qz,qw\nst0,0.5,0,0.5,0,0,0,1\n")
    monkeypatch.setattr(he, "board_poses_from_images", fake)
    code, _, err = run_cli("handeye", "--setup", "eye-to-hand", "--robot-poses", str(poses), "--images", str(tmp_path / "imgs"),
                           "--camera", "c.yaml", "--target", "t.yaml", "-j", "3", "-o", str(tmp_path / "he.yaml"))  # fmt: skip
    assert_one_line_error(code, err, "stop here")
    assert seen["jobs"] == 3 and seen["n"] == 3 and callable(seen["progress"])


def test_quiet_and_verbose_after_the_command(tmp_path: Path) -> None:
    code, out, err = run_cli(
        "synth", "handeye", "--setup", "eye-in-hand", "--out", str(tmp_path / "d"), "--quiet"
    )
    assert code == 0, err
    assert out == "" and (tmp_path / "d" / "robot_poses.csv").exists()  # --quiet: no summary
    code, out, err = run_cli(
        "synth", "handeye", "--setup", "eye-in-hand", "--out", str(tmp_path / "e")
    )
    assert code == 0 and "wrote 15 stations" in out
    code, out, err = run_cli("inspect", str(tmp_path / "d" / "robot_poses.csv"), "-v")
    assert code == 0, err
    code, _, err = run_cli("inspect", "--", "-q")  # after "--" it is an argument
    assert_one_line_error(code, err, "-q")


def test_old_flag_names_are_accepted_but_not_shown() -> None:
    code, out, _ = run_cli("fuse", "--help")
    assert code == 0 and "--imu-time-offset-s" in out and "--theta-a-m-s2" in out
    assert "--imu-time-offset " not in out and "--theta-a " not in out
    code, out, _ = run_cli("localize", "--help")
    assert "--depth-scale-m-per-unit" in out and "--depth-scale " not in out


def test_main_restores_warning_display() -> None:
    before = warnings.showwarning
    run_cli("--help")
    run_cli("inspect", "/nonexistent.yaml")
    assert warnings.showwarning is before


def test_provenance_takes_the_command_from_the_caller(monkeypatch: pytest.MonkeyPatch) -> None:
    from calibkit.io import provenance

    monkeypatch.setattr(sys, "argv", ["something", "else"])
    assert provenance()["command"] is None
    assert provenance(command="calibkit x")["command"] == "calibkit x"


def test_rendering_leaves_the_matplotlib_backend_and_figures_alone(tmp_path: Path) -> None:
    """A notebook user's backend and open figures survive a report."""
    code = f"""
import matplotlib
matplotlib.use("svg")
import matplotlib.pyplot as plt
plt.figure()
from calibkit.evaluate import read_error_table
from calibkit.report import error_report
from calibkit.render.errors import write_error_report
rep = error_report(read_error_table({str(REPO / "tests" / "data" / "published_20_targets.csv")!r}), n_boot=100)
write_error_report(rep, __import__("pathlib").Path({str(tmp_path)!r}))
print(matplotlib.get_backend(), plt.get_fignums())
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["svg", "[1]"]
    assert (tmp_path / "pred_vs_truth.png").stat().st_size > 0


def test_forward_kinematics_is_reentrant_from_threads() -> None:
    from calibkit.kinematics import load_robot

    robot = load_robot("panda")
    Q = robot.random_configurations(64, np.random.default_rng(5))
    ref = np.array([robot.table.fk_reference(q) for q in Q])
    out = np.zeros_like(ref)

    def work(rows: range) -> None:
        for _ in range(20):
            for i in rows:
                out[i] = robot.fk(Q[i])

    threads = [threading.Thread(target=work, args=(range(k, 64, 4),)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_allclose(out, ref, atol=1e-12)


def test_rejection_blocked_by_the_three_view_floor_is_reported(rng: np.random.Generator) -> None:
    """With 3 views, a bad one cannot be dropped: it is kept, listed and warned about."""
    import dataclasses

    from calibkit.intrinsics import CalibrationOptions, calibrate
    from calibkit.synthetic import SCENE_CAMERA, synthetic_observations
    from calibkit.targets import TargetSpec

    spec = TargetSpec(type="checkerboard", inner_corners=(9, 6), square_size_m=0.025)
    obs, _ = synthetic_observations(SCENE_CAMERA, spec, 3, rng, noise_px=0.1)
    bad = obs[1].image_points + rng.normal(0, 3.0, obs[1].image_points.shape)
    obs[1] = dataclasses.replace(obs[1], image_points=bad)
    res = calibrate(
        obs,
        SCENE_CAMERA.size,
        options=CalibrationOptions(cross_validation_folds=0, model_check=False),
    )
    assert [v.name for v in res.flagged_views_kept] == ["view_01"]
    assert not res.rejected_views and len(res.per_view) == 3
    assert any(
        "kept, because rejecting them would leave fewer than 3 views" in w and "view_01" in w
        for w in res.warnings
    )
    assert res.file_fields()["flagged_views_kept"][0]["name"] == "view_01"


def test_transform_constructors_take_the_rotation_first(rng: np.random.Generator) -> None:
    from calibkit import geometry as g

    q = g.quat_xyzw_from_matrix(g.matrix_from_rotvec(rng.normal(size=3)))
    t = rng.normal(size=3)
    T = g.transform_from_quat_xyzw(q, t)
    np.testing.assert_allclose(T, g.make_transform(g.matrix_from_quat_xyzw(q), t))
    np.testing.assert_allclose(
        T, g.transform_from_rotvec(g.rotvec_from_matrix(T[:3, :3]), t), atol=1e-12
    )
    with pytest.warns(DeprecationWarning, match="quaternion first"):
        np.testing.assert_allclose(g.transform_from_quat_xyzw(t, q), T)
