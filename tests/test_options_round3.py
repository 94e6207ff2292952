"""Options and inputs that used to say nothing (issue 32 items 6 and 7): each is one line
(exit 2, nothing written) or a warning that names it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli

from calibkit.workflows import parse_sweep


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("opt-scene") / "scene"
    code, _, err = run_cli("-q", "synth", "scene", "--out", str(root), "--frames", "2")
    assert code == 0, err
    return root


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("sigma_frac=0.1,sigma_frac=0.2", "twice"),
        ("sigma=0.1,sigma_frac=0.2", "twice"),
        ("sigma_frac=0", "outside its range"),
        ("min_valid_ratio=3", "outside its range"),
        ("radius_mm=-5", "outside its range"),
        ("sigma_frac=0.1:0.2:1e-320", "at most 1001"),
    ],
)
def test_sweep_specs_refused(spec: str, words: str, scene: Path, tmp_path: Path) -> None:
    out = tmp_path / "sw"
    code, _, err = run_cli(
        "evaluate", str(scene), "--method", "weighted_centroid", "--sweep", spec, "-o", str(out)
    )
    assert_one_line_error(code, err, words)
    assert not out.exists()


def test_sweep_of_an_unused_parameter_and_edge_optimum(scene: Path, tmp_path: Path) -> None:
    code, _, err = run_cli(
        "evaluate",
        str(scene),
        "--method",
        "weighted_centroid",
        "--sweep",
        "radius_mm=20:40:10",
        "-o",
        str(tmp_path / "a"),
    )
    assert_one_line_error(code, err, "does not use radius_mm")
    code, out, err = run_cli(
        "evaluate",
        str(scene),
        "--method",
        "weighted_centroid",
        "--sweep",
        "kappa_mm=1:2:1",
        "-o",
        str(tmp_path / "b"),
    )
    assert code == 0, err
    assert "edge of the grid" in out
    assert parse_sweep("kappa_mm=5:15:5") == {"kappa_mm": [5.0, 10.0, 15.0]}


def _boxes_csv(d: Path, rows: list[str]) -> Path:
    p = d / "boxes.csv"
    p.write_text("frame,class,x0,y0,x1,y1,conf\n" + "\n".join(rows) + "\n")
    return p


@pytest.mark.parametrize(
    ("row", "words"),
    [
        ("frame_000,0.7,100,100,140,140,0.9", "not a whole number"),
        ("frame_000,0,100,100,140,140,1.7", "not a probability"),
        ("frame_000,0,-1e300,100,1e300,140,0.9", "beyond"),
    ],
)
def test_boxes_csv_values(row: str, words: str, scene: Path, tmp_path: Path) -> None:
    boxes = _boxes_csv(tmp_path, [row])
    code, _, err = run_cli(
        "localize",
        "--camera",
        str(scene / "camera.yaml"),
        "--depth",
        str(scene / "depth"),
        "--boxes",
        str(boxes),
        "-o",
        str(tmp_path / "p.csv"),
    )
    assert_one_line_error(code, err, words)
    assert "RuntimeWarning" not in err and not (tmp_path / "p.csv").exists()


@pytest.mark.parametrize("conf", ["1.7", "nan", "-0.1"])
def test_yolo_confidence(conf: str, scene: Path, tmp_path: Path) -> None:
    labels = tmp_path / "labels"
    labels.mkdir()
    for p in sorted((scene / "labels").glob("*.txt")):
        (labels / p.name).write_text(f"0 0.5 0.5 0.1 0.1 {conf}\n")
    code, _, err = run_cli(
        "localize",
        "--camera",
        str(scene / "camera.yaml"),
        "--depth",
        str(scene / "depth"),
        "--boxes",
        str(labels),
        "--min-confidence",
        "0.5",
        "-o",
        str(tmp_path / "p.csv"),
    )
    assert_one_line_error(code, err, "confidence")


def test_robot_calibrate_empty_params(tmp_path: Path) -> None:
    code, _, err = run_cli(
        "robot",
        "calibrate",
        "ur5e",
        "--joints",
        str(tmp_path / "j.csv"),
        "--target-poses",
        str(tmp_path / "t.csv"),
        "--setup",
        "eye-in-hand",
        "-o",
        str(tmp_path / "o.yaml"),
        "--params",
        ",",
    )
    assert_one_line_error(code, err, "no parameter")


@pytest.mark.parametrize(
    ("key", "words"),
    [
        ("id: 7", "did you mean"),
        ("square_size: 0.025", "has no unit"),
        ("colour: red", "unknown key"),
    ],
)
def test_target_spec_unknown_keys(key: str, words: str, tmp_path: Path) -> None:
    spec = tmp_path / "board.yaml"
    text = "kind: target\ntype: checkerboard\ninner_corners: [9, 6]\n"
    if not key.startswith("square_size"):
        text += "square_size_m: 0.025\n"
    spec.write_text(text + key + "\n")
    code, _, err = run_cli("target", "render", str(spec), "-o", str(tmp_path / "b.png"))
    assert_one_line_error(code, err, words)
    assert not (tmp_path / "b.png").exists()


def test_report_of_huge_values(tmp_path: Path) -> None:
    src = tmp_path / "huge.csv"
    rows = "".join(f"t{i},1e308,1e308,1e308,-1e308,-1e308,-1e308\n" for i in range(6))
    src.write_text("target_id,true_x,true_y,true_z,pred_x,pred_y,pred_z\n" + rows)
    code, _, err = run_cli("report", str(src), "-o", str(tmp_path / "r"))
    assert_one_line_error(code, err, "beyond")
    assert not (tmp_path / "r").exists()


def test_quiet_failed_verdict_still_prints(tmp_path: Path) -> None:
    """Issue 25 item 4: `report … --max-rmse-mm … -q` exits 3 and says why."""
    from conftest import REPO

    src = REPO / "tests" / "data" / "published_20_targets.csv"
    code, out, err = run_cli(
        "-q", "report", str(src), "-o", str(tmp_path / "r"), "--max-rmse-mm", "x=1"
    )
    assert code == 3 and not out
    assert "verdict: FAIL" in err and "FAIL all x rmse" in err


def test_evaluate_handeye_of_another_rig_refused(tmp_path: Path) -> None:
    """Issue 25 item 4: a hand-eye file that is not the dataset's mount gave 385 mm RMSE,
    exit 0; the dataset holds its true mount, so the two are compared."""
    import yaml

    from calibkit.geometry import make_transform, matrix_from_rotvec

    scene = tmp_path / "eh"
    assert (
        run_cli("-q", "synth", "scene", "--out", str(scene), "--eye-in-hand", "--frames", "2")[0]
        == 0
    )
    truth = yaml.safe_load((scene / "handeye_truth.yaml").read_text())
    T = np.asarray(truth["T_ee_cam"]["matrix"])

    def result(dT: np.ndarray, name: str, key: str = "T_ee_cam") -> Path:
        doc = {**truth, key: {"matrix": (T @ dT).tolist()}}
        if key != "T_ee_cam":
            doc.pop("T_ee_cam")
            doc["setup"] = "eye-to-hand"
        p = tmp_path / name
        p.write_text(yaml.safe_dump(doc))
        return p

    far = result(make_transform(matrix_from_rotvec([0, 0, 0.5]), [0.2, 0, 0]), "far.yaml")
    code, _, err = run_cli("evaluate", str(scene), "--handeye", str(far), "-o", str(tmp_path / "a"))
    assert_one_line_error(code, err, "another rig")
    near = result(make_transform(matrix_from_rotvec([0, 0, 0.03]), [0.02, 0, 0]), "near.yaml")
    code, _, err = run_cli(
        "evaluate", str(scene), "--handeye", str(near), "-o", str(tmp_path / "b")
    )
    assert code == 0 and "from the dataset's true mount" in err, err
    exact = result(np.eye(4), "exact.yaml")
    code, _, err = run_cli(
        "evaluate", str(scene), "--handeye", str(exact), "-o", str(tmp_path / "c")
    )
    assert code == 0 and "true mount" not in err, err
