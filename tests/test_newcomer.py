"""What a newcomer trips over (issue 26 part B): each item as the user meets it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml
from conftest import run_cli

from calibkit.render.document import md_to_html
from calibkit.targets import paper_for

ROOT = Path(__file__).resolve().parents[1]


def test_examples_refuse_a_python_without_calibkit_in_one_line() -> None:
    """``python examples/…`` with a Python that lacks calibkit (-S: no site-packages)."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for ex in sorted((ROOT / "examples").glob("[a-z]*.py")):
        r = subprocess.run(
            [sys.executable, "-S", str(ex)], capture_output=True, text=True, timeout=60, env=env
        )
        assert r.returncode == 1 and "Traceback" not in r.stderr, (ex.name, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "activate" in lines[0] and "calibkit" in lines[0], (
            ex.name,
            lines,
        )


def test_robot_show_yaml_is_a_table_file(tmp_path: Path) -> None:
    code, text, err = run_cli("robot", "show", "scara5", "--yaml")
    assert code == 0, err
    f = tmp_path / "my_scara.yaml"
    f.write_text(text)
    assert yaml.safe_load(text)["kind"] == "robot"
    a = run_cli("fk", "--robot", str(f), "--joints", "10,20,30,40,50", "--deg")
    b = run_cli("fk", "--robot", "scara5", "--joints", "10,20,30,40,50", "--deg")
    assert a[0] == b[0] == 0 and a[1] == b[1]


def test_target_render_says_the_paper(tmp_path: Path) -> None:
    assert paper_for(200, 270) == "A4 portrait or Letter portrait"
    assert paper_for(200, 280) == "A4 portrait or Tabloid portrait"  # 280 mm > Letter's 279.4
    assert paper_for(315, 262) == "A3 landscape or Tabloid landscape"
    assert paper_for(390.1, 322.1).startswith("A2 portrait")
    assert "larger than A0" in paper_for(2000, 2000)
    code, text, err = run_cli("target", "render", str(ROOT / "targets" / "checkerboard_9x6_25mm.yaml"),
                              "-o", str(tmp_path / "b.pdf"))  # fmt: skip
    assert code == 0, err
    assert "mm, fits A" in text and "100 %" in text


def test_report_html_renders_italics() -> None:
    html = md_to_html("*Accuracy* is from the means; 2 * 3 * 4 stays; a*b*c stays; **bold**")
    assert "<em>Accuracy</em>" in html and "2 * 3 * 4" in html and "a*b*c" in html
    assert "<b>bold</b>" in html and "*Accuracy*" not in html


def test_robot_calibrate_explains_the_condition_number(tmp_path: Path) -> None:
    d = tmp_path / "kin"
    assert run_cli("synth", "handeye", "--setup", "eye-in-hand", "--robot", "ur5e", "--kinematic-error",
                   "typical", "--stations", "30", "--out", str(d))[0] == 0  # fmt: skip
    code, text, err = run_cli("robot", "calibrate", "ur5e", "--joints", str(d / "joints.csv"), "--target-poses",
                              str(d / "target_poses.csv"), "--setup", "eye-in-hand", "--folds", "0",
                              "-o", str(tmp_path / "c.yaml"))  # fmt: skip
    assert code == 0, err
    assert "condition number" in text and "column-scaled Jacobian" in text
    assert "conditioned" in text or "trade off" in text


def test_clean_handeye_sets_keep_their_stations_and_corrupted_ones_are_found() -> None:
    """Clean 15-station sets (either setup, the noise split at random between the arm and
    the board, 0.3° / 2 mm per axis in all) lose a station in at most 2 % of sets; a
    corrupted robot pose (2–5°, 10–30 mm) is excluded in at least 98 % (issue 26 B)."""
    import numpy as np

    from calibkit.geometry import make_transform, matrix_from_rotvec
    from calibkit.handeye import Station, calibrate_handeye
    from calibkit.synthetic import synth_handeye_stations

    rng = np.random.default_rng(2026)
    n_sets, lost, found = 80, 0, 0
    for k in range(n_sets):
        setup = ("eye-in-hand", "eye-to-hand")[k % 2]
        share = rng.uniform()
        rob = (0.3 * np.sqrt(share), 2.0 * np.sqrt(share))
        cam = (0.3 * np.sqrt(1 - share), 2.0 * np.sqrt(1 - share))
        clean, _ = synth_handeye_stations(setup, 15, rng, robot_noise=rob, camera_noise=cam)
        lost += bool(calibrate_handeye(clean, setup=setup, verify=False).excluded)
        i = int(rng.integers(15))
        ax, d = rng.normal(size=3), rng.normal(size=3)
        D = make_transform(matrix_from_rotvec(np.radians(rng.uniform(2, 5)) * ax / np.linalg.norm(ax)),
                           1e-3 * rng.uniform(10, 30) * d / np.linalg.norm(d))  # fmt: skip
        dirty = list(clean)
        dirty[i] = Station(clean[i].id, clean[i].T_base_ee @ D, clean[i].T_cam_target)
        res = calibrate_handeye(dirty, setup=setup, verify=False)
        found += clean[i].id in {e.id for e in res.excluded}
    assert lost <= 0.02 * n_sets + 1, lost  # 2 % of 80 sets, plus one for the draw
    assert found >= 0.98 * n_sets, found


RS_ENUMERATE = """Device info:
    Name                          : \tIntel RealSense D435I
    Serial Number                 : \t123456789012

Intrinsic Parameters:

 Intrinsic of "Depth" / 1280x720 / {Z16}
  Width:      \t1280
  Height:     \t720
  PPX:        \t636.872924804688
  PPY:        \t362.549957275391
  Fx:         \t641.552734375
  Fy:         \t641.552734375
  Distortion: \tBrown Conrady
  Coeffs:     \t0  \t0  \t0  \t0  \t0
  FOV (deg):  \t89.85 x 58.62

 Intrinsic of "Color" / 1280x720 / {YUYV/BGR8/RGBA8/BGRA8/Y16/RGB8/RAW16}
  Width:      \t1280
  Height:     \t720
  PPX:        \t641.691955566406
  PPY:        \t365.293914794922
  Fx:         \t909.304748535156
  Fy:         \t908.937072753906
  Distortion: \tInverse Brown Conrady
  Coeffs:     \t0  \t0  \t0  \t0  \t0
  FOV (deg):  \t69.59 x 43.2

 Intrinsic of "Infrared 1" / 848x480 / {Y8/UYVY}
Intrinsic NOT available!

Motion Intrinsic Parameters:

Motion Intrinsic of "Accel"\t  MOTION_XYZ32F
Bias Variances: \t0.000000000000000  0.000000000000000  0.000000000000000
"""


def test_rs_enumerate_devices_text_is_a_camera_file(tmp_path: Path) -> None:
    """The text ``rs-enumerate-devices -c`` prints (the layout of librealsense's
    tools/enumerate-devices), as the guide says to save it."""
    from calibkit.camera import load_camera, load_camera_document

    src = tmp_path / "rs_intrinsics.txt"
    src.write_text(RS_ENUMERATE)
    code, _, err = run_cli("convert", str(src), str(tmp_path / "c.yaml"))
    assert code == 2 and "several streams" in err and "Color 1280x720" in err, err
    code, _, err = run_cli(
        "convert", str(src), str(tmp_path / "c.yaml"), "--camera-name", "Color 1280x720"
    )
    assert code == 0, err
    cam = load_camera(tmp_path / "c.yaml")
    assert (cam.width, cam.height, cam.model) == (1280, 720, "plumb_bob")
    assert abs(cam.fx - 909.304748535156) < 1e-9 and abs(cam.cy - 365.293914794922) < 1e-9
    depth = load_camera_document(src, camera_name="depth")[0]
    assert abs(depth.fx - 641.552734375) < 1e-12
    code, _, err = run_cli(
        "convert", str(tmp_path / "c.yaml"), str(tmp_path / "back.txt"), "--to", "rs-enumerate"
    )
    assert code == 2 and "read, not written" in err
    # a .txt that is not rs-enumerate output still asks for its pose format
    (tmp_path / "poses.txt").write_text("1 0 0 0 0 0 0 1\n")
    code, _, err = run_cli("convert", str(tmp_path / "poses.txt"), str(tmp_path / "p.csv"))
    assert code == 2 and "tum|kitti|matrix4x4" in err


def test_synth_handeye_mount_rehearses_a_papers_rig(tmp_path: Path) -> None:
    """--mount: the paper's hand-eye (muskmelon: t = (-110, 50, -26) mm) as the truth, and
    a clean rehearsal without a WARNING."""
    import numpy as np

    mount = tmp_path / "paper.yaml"
    mount.write_text(
        "kind: handeye\nsetup: eye-in-hand\nT_ee_cam:\n  translation_m: [-0.110, 0.050, -0.026]\n"
        "  quaternion_xyzw: [0.0, 0.0, 0.7071067811865476, 0.7071067811865476]\n"
    )
    d = tmp_path / "he"
    code, _, err = run_cli(
        "synth", "handeye", "--setup", "eye-in-hand", "--out", str(d), "--mount", str(mount)
    )
    assert code == 0, err
    truth = yaml.safe_load((d / "truth.yaml").read_text())
    T = np.array(truth["T_ee_cam"])
    assert np.allclose(T[:3, 3], [-0.110, 0.050, -0.026]) and np.allclose(
        T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    )
    code, _, err = run_cli("handeye", "--setup", "eye-in-hand", "--robot-poses", str(d / "robot_poses.csv"),
                           "--target-poses", str(d / "target_poses.csv"), "-o", str(tmp_path / "he.yaml"))  # fmt: skip
    assert code == 0 and "WARNING" not in err, err
    code, _, err = run_cli(
        "synth",
        "handeye",
        "--setup",
        "eye-to-hand",
        "--out",
        str(tmp_path / "x"),
        "--mount",
        str(mount),
    )
    assert code == 2 and "eye-to-hand" in err


def test_synth_handeye_stream_rehearses_handeye_stream(tmp_path: Path) -> None:
    """synth handeye --stream writes the TUM streams handeye stream reads; the clock offset
    and X come back (0.05° / 0.3 mm board noise: the offset to a few ms, X within 1 mm)."""
    import numpy as np

    d = tmp_path / "st"
    code, _, err = run_cli("synth", "handeye", "--setup", "eye-to-hand", "--out", str(d), "--stream", "--offset-s=-0.15",
                           "--stations", "12", "--seed", "4")  # fmt: skip
    assert code == 0, err
    code, _, err = run_cli("handeye", "stream", "--setup", "eye-to-hand", "--robot-stream", str(d / "robot.tum"),
                           "--target-stream", str(d / "board.tum"), "-o", str(tmp_path / "he.yaml"))  # fmt: skip
    assert code == 0, err
    got = yaml.safe_load((tmp_path / "he.yaml").read_text())
    truth = yaml.safe_load((d / "truth.yaml").read_text())
    assert abs(got["stream"]["clock_offset_s"] - -0.15) < 0.005
    T = np.array(
        got["T_base_cam"]["matrix"] if isinstance(got["T_base_cam"], dict) else got["T_base_cam"]
    )
    assert np.linalg.norm(T[:3, 3] - np.array(truth["T_base_cam"])[:3, 3]) < 1e-3
    code, _, err = run_cli("synth", "handeye", "--setup", "eye-in-hand", "--out", str(tmp_path / "x"), "--stream",
                           "--corrupt", "2")  # fmt: skip
    assert code == 2 and "clean session" in err
