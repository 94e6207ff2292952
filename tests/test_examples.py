"""examples/: every published pipeline runs end to end through the CLI at reduced size
(--quick), prints its paper-style tables, and its numbers agree with the truth it was
generated from (tolerances from the injected noise: robot-noise regime 0.1° / 1 mm per
station, 1.5 mm depth noise at 1 m)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

#: The five published pipelines end to end (about a minute together): behind the slow
#: marker; .ci/run runs them after the default suite.
pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name: str, out: Path) -> str:
    r = subprocess.run([sys.executable, str(EXAMPLES / name), "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    return r.stdout


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def _metric(path: Path, axis: str, **where: str) -> dict[str, str]:
    return next(
        r for r in _rows(path) if r["axis"] == axis and all(r[k] == v for k, v in where.items())
    )


def _T(path: Path, key: str) -> np.ndarray:
    doc = yaml.safe_load(path.read_text())
    return np.array(doc[key]["matrix"] if isinstance(doc[key], dict) else doc[key], float)


def test_every_example_is_linked_from_the_guide() -> None:
    guide = (EXAMPLES.parent / "docs" / "guide.md").read_text()
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_"))
    assert len(scripts) == 5
    for s in scripts:
        assert f"examples/{s}" in guide, s
        head = (EXAMPLES / s).read_text().split('"""')[1]
        assert "Paper:" in head and ("doi.org/10." in head or "could not be confirmed" in head), s


def test_muskmelon_rm65b(tmp_path: Path) -> None:
    out = _run("muskmelon_pollination_rm65b.py", tmp_path)
    assert "hand-eye calibration" in out and "flower localisation" in out
    # the paper's pipeline first: Table 7, ten targets (quick), the RMSE row beside the paper's
    assert out.index("Table 7") < out.index("calibkit: hand-eye")
    t7 = out[out.index("Table 7") : out.index("calibkit: hand-eye")]
    assert sum(ln.split()[0].isdigit() for ln in t7.splitlines() if ln.strip()) == 10
    rmse = [
        float(v) for v in next(ln for ln in t7.splitlines() if ln.startswith("RMSE")).split()[1:]
    ]
    # 1.5 mm depth noise at 1 m growing with z² (167-952 mm), box-centre pixels (±0.5 px)
    assert len(rmse) == 3 and all(0 < v < 3.0 for v in rmse), rmse
    T, T0 = (
        _T(tmp_path / "handeye.yaml", "T_ee_cam"),
        _T(tmp_path / "handeye_data" / "truth.yaml", "T_ee_cam"),
    )
    assert np.linalg.norm(T[:3, 3] - T0[:3, 3]) < 0.004
    assert (
        float(_metric(tmp_path / "flower_report" / "metrics.csv", "3d", occlusion="all")["rmse_mm"])
        < 20
    )


def test_apple_aubo_c5(tmp_path: Path) -> None:
    out = _run("apple_picking_aubo_c5.py", tmp_path)
    assert "tsai" in out and "lsq" in out and "verified on 5 new poses" in out
    for m in ("tsai", "lsq"):
        v = _rows(tmp_path / f"verify_{m}.csv")
        assert len(v) == 5 and np.mean([float(r["position_mm"]) for r in v]) < 6.0
    assert out.index("paper's pipeline: median depth") < out.index("calibkit: sphere fit")
    metrics = tmp_path / "apple_report" / "metrics.csv"
    r = _metric(metrics, "3d", occlusion="all", method="sphere")
    assert float(r["rmse_mm"]) < 15 and float(r["std_abs_mm"]) > 0
    # the box median sits behind the front point by R(1 - √½) = 11.7 mm on an 80 mm apple
    # (the median of a sphere's depths over its disc is at r² = ½); unoccluded, ± noise
    r = _metric(metrics, "3d", occlusion="none", method="median")
    assert 8 < float(r["rmse_mm"]) < 16, r["rmse_mm"]


def test_jujube_aubo_c5(tmp_path: Path) -> None:
    out = _run("jujube_picking_aubo_c5.py", tmp_path)
    assert "targets × 3 trials" in out
    # the paper's estimator (box centre) first, with the paper's rows; calibkit's after
    assert out.index("paper's pipeline: depth at the box centre") < out.index(
        "calibkit: sphere fit"
    )
    assert "paper x" in out
    reps = _rows(tmp_path / "jujube_report" / "repeatability.csv")
    # the box centre's one pixel falls in a depth hole now and then (realistic holes)
    for method, min_trials in (("center", 18), ("sphere", 24)):
        r = {x["axis"]: x for x in reps if x["method"] == method}
        assert int(r["x"]["n_targets"]) >= 8 and int(r["x"]["trials"]) >= min_trials
        for ax in "xyz":
            se, sd = float(r[ax]["target_mae_se_mm"]), float(r[ax]["target_mae_std_mm"])
            assert se == pytest.approx(sd / np.sqrt(int(r[ax]["n_targets"])), rel=1e-3)
            assert float(r[ax]["target_mae_mm"]) < 12


def test_strawberry_vision_imu(tmp_path: Path) -> None:
    out = _run("strawberry_vision_imu.py", tmp_path)
    assert "sweep of weighted_centroid" in out and "by motion intensity" in out
    assert out.index("Paper's cascade") < out.index("calibkit: 3D MAE")
    for level in ("slight", "moderate", "severe"):  # the paper's cascade improves on raw too
        sp = {r["stage_id"]: r for r in _rows(tmp_path / f"fuse_{level}_paper" / "stages.csv")}
        assert float(sp["kalman"]["mae_mm"]) < float(sp["raw"]["mae_mm"])
    for level in ("slight", "moderate", "severe"):
        st = {r["stage_id"]: r for r in _rows(tmp_path / f"fuse_{level}" / "stages.csv")}
        assert float(st["kalman"]["mae_mm"]) < float(st["raw"]["mae_mm"])
        assert float(st["kalman"]["rel_mae_pct"]) == pytest.approx(
            100 * float(st["kalman"]["mae_mm"]) / 45, rel=1e-3
        )
        assert _rows(tmp_path / f"fuse_{level}" / "stages_by_motion.csv")


def test_xarm_pixel_camera_tool_base(tmp_path: Path) -> None:
    from calibkit.io import read_poses_csv

    out = _run("xarm_grasping_eye_in_hand.py", tmp_path)
    assert "pixel (box centre)" in out and "tool (TCP)" in out
    X = _T(tmp_path / "handeye.yaml", "T_ee_cam")
    robot = read_poses_csv(tmp_path / "blocks" / "robot_poses.csv").by_id()
    T_ee_tool = np.eye(4)
    T_ee_tool[2, 3] = 0.172
    for r in (x for x in _rows(tmp_path / "blocks.csv") if x["status"] == "ok"):
        p = {
            f: np.array([float(r[f"{a}_{f}_m"]) for a in "xyz"] + [1.0])
            for f in ("cam", "tool", "base")
        }
        T_be = robot[r["frame"]]
        assert np.allclose(T_be @ X @ p["cam"], p["base"], atol=2e-6)
        assert np.allclose(T_be @ T_ee_tool @ p["tool"], p["base"], atol=2e-6)
    assert (
        float(
            _metric(
                tmp_path / "blocks_report" / "metrics.csv", "3d", occlusion="all", method="center"
            )["rmse_mm"]
        )
        < 8
    )
