"""calibkit — calibration and metrology for robot vision.

Intrinsics, hand-eye, kinematics, localisation and error reports, with frames
and units in every name (``T_base_ee`` maps ee-frame points into the base
frame; metres and radians inside; quaternions ``[x, y, z, w]``).

Importing :mod:`calibkit` is cheap: submodules load on first use, e.g.
``calibkit.geometry`` or ``from calibkit.camera import CameraModel``. The map of the
modules is ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Every public module, loaded on first attribute access (``calibkit.fusion`` …).
_SUBMODULES = (
    "camera",
    "cli",
    "datasets",
    "demo",
    "detect",
    "detectors",
    "errors",
    "evaluate",
    "exports",
    "fields",
    "formats",
    "frames",
    "fusion",
    "geometry",
    "handeye",
    "imagefiles",
    "intrinsics",
    "io",
    "kincal",
    "kinematics",
    "localize",
    "metrics",
    "paths",
    "pose_io",
    "posestream",
    "render",
    "report",
    "results",
    "synthetic",
    "targets",
    "tracking",
    "urdf",
    "workflows",
)

__all__ = ["__version__", *_SUBMODULES]


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"calibkit.{name}")
    raise AttributeError(f"module 'calibkit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
