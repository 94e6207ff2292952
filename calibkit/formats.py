"""Readers and writers for formats other tools use (more in the interoperability work).

* ViSP ``vpPoseVector`` YAML: ``rows: 6, cols: 1, data: [[tx], [ty], [tz], [tux], [tuy], [tuz]]``
  — metres and θu (axis × angle, rad); the pose ``aMb`` of frame b in frame a.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from calibkit.errors import InputError

__all__ = ["read_visp_pose_vector"]


def read_visp_pose_vector(path: str | os.PathLike[str]) -> np.ndarray:
    """A ViSP ``vpPoseVector`` YAML file as a 4x4 transform (translation m, rotation from θu)."""
    from calibkit.geometry import transform_from_rotvec
    from calibkit.io import read_yaml

    p = Path(path)
    doc = read_yaml(p)
    if not isinstance(doc, dict) or "data" not in doc:
        raise InputError(f"{p}: not a ViSP pose vector (expected rows: 6, cols: 1, data: [...])")
    try:
        v = np.asarray(doc["data"], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{p}: pose vector data is not numeric") from None
    if v.size != 6 or int(doc.get("rows", 6)) != 6:
        raise InputError(f"{p}: a pose vector has 6 values [tx ty tz tux tuy tuz], got {v.size}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{p}: pose vector contains NaN")
    return transform_from_rotvec(v[3:], v[:3])
