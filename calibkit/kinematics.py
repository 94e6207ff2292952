"""Robot kinematics from Denavit–Hartenberg tables, computed through pinocchio.

Two conventions, per joint ``i`` (θᵢ = qᵢ + offsetᵢ for revolute joints,
dᵢ + qᵢ for prismatic ones):

* ``mdh`` — modified DH (Craig): ``T_{i-1,i} = RotX(α_{i-1}) · TransX(a_{i-1}) · RotZ(θᵢ) · TransZ(dᵢ)``.
  Row ``i`` holds ``(a_{i-1}, α_{i-1}, dᵢ, offsetᵢ)``.
* ``dh`` — standard DH: ``T_{i-1,i} = RotZ(θᵢ) · TransZ(dᵢ) · TransX(aᵢ) · RotX(αᵢ)``.

Then ``T_base_ee = T_base_link0 · Π T_{i-1,i} · T_flange`` and, with a tool,
``T_base_tool = T_base_ee · T_ee_tool``. ``ee`` is the flange, the frame a robot
controller reports.

A table becomes a pinocchio ``Model`` (revolute-z / prismatic-z joints whose
placements come from the convention), so forward kinematics, frame placements
and Jacobians come from pinocchio. :meth:`Robot.fk_many` evaluates many
configurations at once with batched numpy products over the same joint
placements (a test checks it against pinocchio to 1e-12).

Robot files are YAML (``kind: robot``) with the units stated
(``length_unit: mm|m``, ``angle_unit: deg|rad``) or CSV with units in the column
names (``a_mm, alpha_deg, d_mm, theta_offset_deg``). The shipped library lives in
``calibkit/data/robots/`` (:func:`robot_names`).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import re
import threading
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from calibkit.errors import CalibkitWarning, InputError
from calibkit.io import LENGTH_UNITS_M as LENGTH_UNITS  # the project's one length-unit table

__all__ = [
    "DhProof",
    "Joint",
    "JointMap",
    "Robot",
    "RobotTable",
    "UrdfComparison",
    "compare_with_urdf",
    "load_robot",
    "load_robot_table",
    "read_joints_csv",
    "robot_names",
    "table_from_urdf",
    "urdf_robot",
]

CONVENTIONS = ("dh", "mdh")
JOINT_TYPES = ("revolute", "prismatic")
ANGLE_UNITS = {"rad": 1.0, "deg": np.pi / 180.0}

#: Longest stroke of a prismatic joint, m (a linear axis of a large gantry).
MAX_PRISMATIC_M = 20.0


# --------------------------------------------------------------------------- elementary transforms


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def mdh_link(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Craig's link transform ``RotX(α) · TransX(a) · RotZ(θ) · TransZ(d)`` (m, rad)."""
    return _rot_x(alpha) @ _trans(x=a) @ _rot_z(theta) @ _trans(z=d)


def dh_link(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Standard DH link transform ``RotZ(θ) · TransZ(d) · TransX(a) · RotX(α)`` (m, rad)."""
    return _rot_z(theta) @ _trans(z=d) @ _trans(x=a) @ _rot_x(alpha)


# --------------------------------------------------------------------------- table


@dataclass(frozen=True)
class Joint:
    """One row of a DH / MD-H table, SI units.

    ``a``, ``alpha`` are ``a_{i-1}``, ``α_{i-1}`` in the ``mdh`` convention and
    ``aᵢ``, ``αᵢ`` in ``dh``. Limits are on the joint variable q (rad for
    revolute, m for prismatic); ``None`` means unlimited.
    """

    name: str
    a: float
    alpha: float
    d: float
    theta_offset: float = 0.0
    type: str = "revolute"
    lower: float | None = None
    upper: float | None = None


@dataclass(frozen=True, eq=False)
class JointMap:
    """How a controller reports the joints: ``q_table = A · q_controller + b`` (SI).

    Industrial controllers log joint values that are not the table's: FANUC's J3 is
    coupled to J2, some axes run reversed, zeros differ. A table's ``controller`` block
    states it per joint — ``sign`` (±1), ``offset`` (table units) and ``coupling`` (other
    joints' controller values, each with a factor) — so a controller log is read as it
    is: q_table_i = sign_i · q_i + offset_i + Σ_j coupling_ij · q_j."""

    A: np.ndarray
    b: np.ndarray

    def apply(self, Q: npt.ArrayLike) -> np.ndarray:
        """Table joint values of controller values ``Q`` (n,) or (m, n)."""
        return np.asarray(Q, float) @ self.A.T + self.b


@dataclass(frozen=True, eq=False)
class RobotTable:
    """A robot's kinematic table.

    Attributes
    ----------
    convention : {'dh', 'mdh'}
    joints : tuple of Joint
    T_base_link0 : np.ndarray, shape (4, 4)
        Fixed transform from the robot base frame to the table's frame 0.
    T_flange : np.ndarray, shape (4, 4)
        Fixed transform from the last table frame to the flange ``ee``.
    T_ee_tool : np.ndarray, shape (4, 4), optional
        Tool centre point in the flange frame.
    source : str
        Where the numbers were published.
    """

    name: str
    convention: str
    joints: tuple[Joint, ...]
    T_base_link0: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_flange: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_ee_tool: np.ndarray | None = None
    source: str = ""
    description: str = ""
    #: how the arm's controller reports the joints (None: as the table's variables)
    controller: JointMap | None = None

    def table_joints(self, Q: npt.ArrayLike) -> np.ndarray:
        """The table's joint values of a joint log as the controller wrote it."""
        return np.asarray(Q, float) if self.controller is None else self.controller.apply(Q)

    def __post_init__(self) -> None:
        if self.convention not in CONVENTIONS:
            raise InputError(
                f"unknown convention {self.convention!r}; use 'dh' (standard) or 'mdh' (modified, Craig)"
            )
        if not self.joints:
            raise InputError(f"robot {self.name!r} has no joints")
        for j in self.joints:
            if j.type not in JOINT_TYPES:
                raise InputError(
                    f"joint {j.name}: unknown type {j.type!r}; use revolute or prismatic"
                )
            if j.lower is not None and j.upper is not None and j.lower > j.upper:
                raise InputError(
                    f"joint {j.name}: lower limit {j.lower} is above upper limit {j.upper}"
                )

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def link_transform(self, i: int, q_i: float) -> np.ndarray:
        """``T_{i-1,i}`` of joint ``i`` (0-based) at joint value ``q_i`` (rad or m)."""
        j = self.joints[i]
        theta = j.theta_offset + (q_i if j.type == "revolute" else 0.0)
        d = j.d + (q_i if j.type == "prismatic" else 0.0)
        f = mdh_link if self.convention == "mdh" else dh_link
        return f(j.a, j.alpha, d, theta)

    def fk_reference(self, q: Sequence[float]) -> np.ndarray:
        """``T_base_ee`` by the textbook product of link matrices (plain numpy, no pinocchio).

        Kept as the independent reference the pinocchio path is tested against.
        """
        T = self.T_base_link0.copy()
        for i, qi in enumerate(q):
            T = T @ self.link_transform(i, float(qi))
        return T @ self.T_flange

    def to_mdh(self) -> RobotTable:
        """The same kinematics (identical ``T_base_ee``) in the modified convention."""
        if self.convention == "mdh":
            return self
        js = []
        prev_a, prev_alpha = 0.0, 0.0
        for j in self.joints:
            js.append(dataclasses.replace(j, a=prev_a, alpha=prev_alpha))
            prev_a, prev_alpha = j.a, j.alpha
        last = self.joints[-1]
        T_flange = _trans(x=last.a) @ _rot_x(last.alpha) @ self.T_flange
        return dataclasses.replace(self, convention="mdh", joints=tuple(js), T_flange=T_flange)

    def to_dh(self) -> RobotTable:
        """The same kinematics (identical ``T_base_ee``) in the standard convention."""
        if self.convention == "dh":
            return self
        js = []
        for k, j in enumerate(self.joints):
            nxt = self.joints[k + 1] if k + 1 < len(self.joints) else None
            js.append(
                dataclasses.replace(j, a=nxt.a if nxt else 0.0, alpha=nxt.alpha if nxt else 0.0)
            )
        first = self.joints[0]
        T_base_link0 = self.T_base_link0 @ _rot_x(first.alpha) @ _trans(x=first.a)
        return dataclasses.replace(
            self, convention="dh", joints=tuple(js), T_base_link0=T_base_link0
        )

    def to_dict(self, *, length_unit: str = "m", angle_unit: str = "rad") -> dict[str, Any]:
        """The YAML layout (``kind: robot``) in the given units."""
        from calibkit import __version__
        from calibkit.geometry import quat_xyzw_from_matrix

        L = 1.0 / LENGTH_UNITS[length_unit]
        A = 1.0 / ANGLE_UNITS[angle_unit]

        def tf(T: np.ndarray) -> dict[str, Any]:
            return {
                "translation": (T[:3, 3] * L).tolist(),
                "quaternion_xyzw": quat_xyzw_from_matrix(T[:3, :3]).tolist(),
            }

        rows = []
        for j in self.joints:
            qs = A if j.type == "revolute" else L
            row: dict[str, Any] = {
                "name": j.name,
                "a": j.a * L,
                "alpha": j.alpha * A,
                "d": j.d * L,
                "theta_offset": j.theta_offset * A,
            }
            if j.type != "revolute":
                row["type"] = j.type
            if j.lower is not None or j.upper is not None:
                row["limits"] = [
                    None if j.lower is None else j.lower * qs,
                    None if j.upper is None else j.upper * qs,
                ]
            rows.append(row)
        d: dict[str, Any] = {
            "kind": "robot",
            "calibkit_version": __version__,
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "convention": self.convention,
            "length_unit": length_unit,
            "angle_unit": angle_unit,
            "joints": rows,
        }
        if not np.allclose(self.T_base_link0, np.eye(4), atol=0):
            d["base"] = tf(self.T_base_link0)
        if not np.allclose(self.T_flange, np.eye(4), atol=0):
            d["flange"] = tf(self.T_flange)
        if self.T_ee_tool is not None:
            d["tool"] = tf(self.T_ee_tool)
        if self.controller is not None:
            rows_c = []
            for i, j in enumerate(self.joints):
                qs = A if j.type == "revolute" else L
                row_c: dict[str, Any] = {"sign": int(np.sign(self.controller.A[i, i]))}
                if self.controller.b[i] != 0:
                    row_c["offset"] = float(self.controller.b[i] * qs)
                cpl = {
                    f"J{k + 1}": float(c)
                    for k, c in enumerate(self.controller.A[i])
                    if k != i and c != 0
                }
                if cpl:
                    row_c["coupling"] = cpl
                rows_c.append(row_c)
            d["controller"] = {
                "note": "q_table_i = sign_i * q_i + offset_i + sum_j coupling_ij * q_j "
                "(q: the controller's joint values)",
                "joints": rows_c,
            }
        return d


# --------------------------------------------------------------------------- reading tables

_PI_RE = re.compile(
    r"^\s*([+-])?\s*(\d+(?:\.\d*)?|\.\d+)?\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$", re.I
)


def _number(v: Any, where: str) -> float:
    """A number, or an expression of π such as ``-pi/2`` or ``2*pi/3`` (tables print π)."""
    if isinstance(v, bool) or v is None:
        raise InputError(f"{where}: expected a number, got {v!r}")
    if isinstance(v, (int, float)):
        x = float(v)
    else:
        s = str(v).strip()
        m = _PI_RE.match(s.replace("π", "pi"))
        if m:
            sign = -1.0 if m.group(1) == "-" else 1.0
            x = sign * float(m.group(2) or 1.0) * np.pi / float(m.group(3) or 1.0)
        else:
            try:
                x = float(s)
            except ValueError:
                raise InputError(f"{where}: {v!r} is not a number") from None
    if not np.isfinite(x):
        raise InputError(f"{where}: value is {v!r}")
    return x


def _transform_spec(spec: Any, L: float, A: float, where: str, convention: str) -> np.ndarray:
    """A fixed transform given as translation + quaternion_xyzw / rpy, a 4x4 matrix, or a DH row."""
    from calibkit.geometry import (
        check_quaternion_xyzw,
        check_transform,
        make_transform,
        matrix_from_euler,
        matrix_from_quat_xyzw,
    )

    if not isinstance(spec, Mapping):
        raise InputError(
            f"{where}: expected a mapping (translation + quaternion_xyzw / rpy, matrix, or a, alpha, d, theta)"
        )
    if "matrix" in spec:
        M = np.array(spec["matrix"], dtype=float)
        M = check_transform(M, source=where).copy()
        M[:3, 3] *= L
        return M
    if {"a", "alpha", "d"} & set(spec):
        a = _number(spec.get("a", 0), f"{where}.a") * L
        alpha = _number(spec.get("alpha", 0), f"{where}.alpha") * A
        d = _number(spec.get("d", 0), f"{where}.d") * L
        th = _number(spec.get("theta", 0), f"{where}.theta") * A
        return (mdh_link if convention == "mdh" else dh_link)(a, alpha, d, th)
    t = (
        np.array([_number(v, f"{where}.translation") for v in spec.get("translation", [0, 0, 0])])
        * L
    )
    if t.shape != (3,):
        raise InputError(f"{where}.translation: expected 3 values")
    if "quaternion_xyzw" in spec:
        R = matrix_from_quat_xyzw(
            check_quaternion_xyzw(np.array(spec["quaternion_xyzw"], float), source=where)
        )
    elif "rpy" in spec:
        # URDF rpy: fixed-axis roll about x, pitch about y, yaw about z (extrinsic 'xyz').
        rpy = [_number(v, f"{where}.rpy") * A for v in spec["rpy"]]
        R = matrix_from_euler(rpy, "xyz", degrees=False)
    elif "quaternion" in spec:
        raise InputError(
            f"{where}: bare 'quaternion' is ambiguous; write quaternion_xyzw: [x, y, z, w]"
        )
    else:
        R = np.eye(3)
    return make_transform(R, t)


def _check_magnitudes(lengths_m: Sequence[float], length_unit: str, where: str) -> None:
    """Warn when the declared length unit does not fit the numbers (mm read as m, or m as mm)."""
    big = max((abs(x) for x in lengths_m), default=0.0)
    if length_unit == "m" and big > 5.0:
        warnings.warn(
            f"{where}: a length of {big:g} m in a robot table; are the values millimetres?",
            CalibkitWarning,
            stacklevel=3,
        )
    if length_unit == "mm" and 0 < big < 0.005:
        warnings.warn(
            f"{where}: longest link {big * 1000:g} mm; are the values metres?",
            CalibkitWarning,
            stacklevel=3,
        )


def _joint_from_row(row: Mapping[str, Any], k: int, L: float, A: float, where: str) -> Joint:
    name = str(row.get("name", f"joint{k + 1}"))
    w = f"{where}: joint {k + 1} ({name})"
    missing = [c for c in ("a", "alpha", "d") if c not in row]
    if missing:
        raise InputError(
            f"{w}: missing {', '.join(missing)}; each joint needs a, alpha, d (and theta_offset)"
        )
    jtype = str(row.get("type", "revolute")).lower()
    if jtype not in JOINT_TYPES:
        raise InputError(f"{w}: unknown joint type {jtype!r}; use revolute or prismatic")
    qs = A if jtype == "revolute" else L
    lo = hi = None
    lim = row.get("limits")
    if lim is not None:
        if not isinstance(lim, Sequence) or len(lim) != 2:
            raise InputError(f"{w}: limits must be [lower, upper]")
        lo = None if lim[0] is None else _number(lim[0], f"{w} lower limit") * qs
        hi = None if lim[1] is None else _number(lim[1], f"{w} upper limit") * qs
    if "lower" in row and row["lower"] not in (None, ""):
        lo = _number(row["lower"], f"{w} lower limit") * qs
    if "upper" in row and row["upper"] not in (None, ""):
        hi = _number(row["upper"], f"{w} upper limit") * qs
    if lo is not None and hi is not None and lo > hi:
        raise InputError(f"{w}: lower limit is above the upper limit")
    return Joint(
        name=name,
        a=_number(row["a"], f"{w}.a") * L,
        alpha=_number(row["alpha"], f"{w}.alpha") * A,
        d=_number(row["d"], f"{w}.d") * L,
        theta_offset=_number(row.get("theta_offset", 0.0), f"{w}.theta_offset") * A,
        type=jtype,
        lower=lo,
        upper=hi,
    )


def _convention(value: Any, source: str) -> str:
    conv = str(value or "").strip().lower()
    conv = {
        "modified": "mdh",
        "modified_dh": "mdh",
        "craig": "mdh",
        "standard": "dh",
        "standard_dh": "dh",
        "classic": "dh",
    }.get(conv, conv)
    if conv not in CONVENTIONS:
        raise InputError(
            f"{source}: unknown or missing convention {value!r}; use dh (standard) or mdh (modified, Craig)"
        )
    return conv


def _controller_from_doc(
    spec: Any, joints: Sequence[Joint], L: float, A: float, source: str
) -> JointMap:
    """The ``controller:`` block of a table (see :class:`JointMap`)."""
    rows = spec.get("joints") if isinstance(spec, Mapping) else None
    n = len(joints)
    if not isinstance(rows, Sequence) or isinstance(rows, str) or len(rows) != n:
        raise InputError(
            f"{source}: controller: needs 'joints', a list of {n} entries (sign, offset, coupling), "
            "one per joint"
        )
    M, b = np.zeros((n, n)), np.zeros(n)
    by_name = {j.name: k for k, j in enumerate(joints)} | {f"J{k + 1}": k for k in range(n)}
    for i, (row, j) in enumerate(zip(rows, joints, strict=True)):
        w = f"{source}: controller joint {i + 1} ({j.name})"
        row = row or {}
        if not isinstance(row, Mapping):
            raise InputError(f"{w}: expected a mapping with sign, offset, coupling")
        unknown = sorted(set(map(str, row)) - {"sign", "offset", "coupling"})
        if unknown:
            raise InputError(f"{w}: unknown key {unknown[0]!r} (sign, offset, coupling)")
        sign = row.get("sign", 1)
        if sign not in (1, -1):
            raise InputError(f"{w}: sign must be 1 or -1, got {sign!r}")
        M[i, i] = float(sign)
        qs = A if j.type == "revolute" else L
        b[i] = _number(row.get("offset", 0.0), f"{w} offset") * qs
        cpl = row.get("coupling") or {}
        if not isinstance(cpl, Mapping):
            raise InputError(f"{w}: coupling must map joints (J2 or a name) to factors")
        for other, c in cpl.items():
            k = by_name.get(str(other))
            if k is None or k == i:
                raise InputError(f"{w}: coupling names {other!r}, not another joint of the table")
            if joints[k].type != j.type:
                raise InputError(
                    f"{w}: coupling to {joints[k].name} mixes a revolute and a prismatic joint"
                )
            M[i, k] = _number(c, f"{w} coupling {other}")
    if abs(np.linalg.det(M)) < 1e-9:
        raise InputError(
            f"{source}: controller: the joint map is singular (two joints read as one)"
        )
    return JointMap(M, b)


def robot_table_from_dict(doc: Mapping[str, Any], *, source: str = "robot") -> RobotTable:
    """Build a :class:`RobotTable` from the YAML layout (``kind: robot``)."""
    if not isinstance(doc, Mapping):
        raise InputError(f"{source}: expected a mapping with kind: robot")
    if doc.get("kind", "robot") != "robot":
        raise InputError(f"{source}: is a calibkit '{doc.get('kind')}' file, not a robot table")
    conv = _convention(doc.get("convention"), source)
    lu, au = doc.get("length_unit"), doc.get("angle_unit")
    if lu not in LENGTH_UNITS or au not in ANGLE_UNITS:
        raise InputError(
            f"{source}: declare the units: length_unit: {'|'.join(LENGTH_UNITS)} and angle_unit: deg|rad "
            f"(got length_unit={lu!r}, angle_unit={au!r})"
        )
    L, A = LENGTH_UNITS[lu], ANGLE_UNITS[au]
    rows = doc.get("joints")
    if not isinstance(rows, Sequence) or isinstance(rows, str) or not rows:
        raise InputError(f"{source}: 'joints' must be a non-empty list of joint rows")
    joints = []
    for k, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise InputError(
                f"{source}: joint {k + 1}: expected a mapping with name, a, alpha, d, theta_offset"
            )
        joints.append(_joint_from_row(row, k, L, A, source))
    names = [j.name for j in joints]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"{source}: duplicate joint name(s) {', '.join(dup)}")
    _check_magnitudes([v for j in joints for v in (j.a / L, j.d / L)], lu, source)
    kw: dict[str, Any] = {}
    if "base" in doc:
        kw["T_base_link0"] = _transform_spec(doc["base"], L, A, f"{source}: base", conv)
    if "flange" in doc:
        kw["T_flange"] = _transform_spec(doc["flange"], L, A, f"{source}: flange", conv)
    if doc.get("tool") is not None:
        kw["T_ee_tool"] = _transform_spec(doc["tool"], L, A, f"{source}: tool", conv)
    if doc.get("controller") is not None:
        kw["controller"] = _controller_from_doc(doc["controller"], joints, L, A, source)
    return RobotTable(
        name=str(doc.get("name", Path(source).stem)),
        convention=conv,
        joints=tuple(joints),
        source=str(doc.get("source", "")),
        description=str(doc.get("description", "")),
        **kw,
    )


_UNIT_COL = re.compile(r"^(a|alpha|d|theta_offset)_(m|mm|cm|deg|rad)$")


def _robot_table_from_csv(path: Path, convention: str | None) -> RobotTable:
    from calibkit.io import read_csv_table
    from calibkit.paths import read_text

    meta: dict[str, str] = {}
    for line in read_text(path, what="robot table", encoding="utf-8-sig").splitlines():
        s = line.strip()
        if s.startswith("#") and ":" in s:
            k, v = s[1:].split(":", 1)
            meta[k.strip().lower()] = v.strip()
    table = read_csv_table(path)
    src = table.source
    cols: dict[str, tuple[str, str]] = {}
    for h in table.header:
        m = _UNIT_COL.match(h)
        if m:
            cols[m.group(1)] = (h, m.group(2))
    bare = [h for h in ("a", "alpha", "d", "theta_offset") if h in table.header]
    if bare:
        raise InputError(
            f"{src}: column(s) {', '.join(bare)} do not declare a unit; name them like a_mm, alpha_deg, d_mm, theta_offset_deg"
        )
    missing = [c for c in ("a", "alpha", "d", "theta_offset") if c not in cols]
    if missing:
        raise InputError(
            f"{src}: missing column(s) {', '.join(c + '_<unit>' for c in missing)}; found: {', '.join(table.header)}"
        )
    for c, (h, u) in cols.items():
        want = ANGLE_UNITS if c in ("alpha", "theta_offset") else LENGTH_UNITS
        if u not in want:
            raise InputError(
                f"{src}: column {h}: unit {u!r} is not a {'angle' if want is ANGLE_UNITS else 'length'} unit"
            )
    conv = convention or meta.get("convention")
    if conv is None:
        raise InputError(
            f"{src}: state the convention: a line '# convention: dh' or '# convention: mdh' above the header"
        )
    if not table.rows:
        raise InputError(f"{src}: no joint rows under the header")
    theta_scale = ANGLE_UNITS[cols["theta_offset"][1]]
    d_scale = LENGTH_UNITS[cols["d"][1]]
    joints = []
    raw_lengths = []
    for k, (r, line) in enumerate(zip(table.rows, table.lines, strict=True)):
        row = dict(zip(table.header, r, strict=True))
        w = f"{src}: line {line}"
        si: dict[str, Any] = {}
        for c, (h, u) in cols.items():
            scale = ANGLE_UNITS[u] if c in ("alpha", "theta_offset") else LENGTH_UNITS[u]
            si[c] = _number(row[h], f"{w}, column {h}") * scale
            if c in ("a", "d"):
                raw_lengths.append(si[c] / LENGTH_UNITS[cols["d"][1]])
        jtype = (row.get("type") or "revolute").lower()
        qs = theta_scale if jtype == "revolute" else d_scale
        for lim in ("lower", "upper"):
            if row.get(lim):
                si[lim] = _number(row[lim], f"{w}, column {lim}") * qs
        si["name"] = row.get("name") or f"joint{k + 1}"
        si["type"] = jtype
        joints.append(_joint_from_row(si, k, 1.0, 1.0, w))
    _check_magnitudes(raw_lengths, cols["d"][1], src)
    return RobotTable(
        name=meta.get("name", path.stem),
        convention=_convention(conv, src),
        joints=tuple(joints),
        source=meta.get("source", ""),
        description=meta.get("description", ""),
    )


def load_robot_table(path: str | Path, *, convention: str | None = None) -> RobotTable:
    """Read a robot table from YAML (``kind: robot``) or CSV (units in column names)."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: file not found")
    if p.suffix.lower() == ".csv":
        return _robot_table_from_csv(p, convention)
    from calibkit.io import read_yaml

    doc = read_yaml(p)
    if convention is not None and isinstance(doc, dict):
        doc["convention"] = convention
    return robot_table_from_dict(doc, source=str(p))


def _library() -> Any:
    return resources.files("calibkit") / "data" / "robots"


def robot_names() -> list[str]:
    """Names of the robots shipped with calibkit (``calibkit robot list``)."""
    return sorted(p.name[:-5] for p in _library().iterdir() if p.name.endswith(".yaml"))


def load_robot(
    name_or_path: str | os.PathLike[str] | Robot,
    *,
    base_frame: str | None = None,
    tip_frame: str | None = None,
) -> Robot:
    """A :class:`Robot` from a library name (``calibkit robot list``), a table file
    (``.yaml`` / ``.csv``) or a URDF (``.urdf``: the chain ``base_frame`` → ``tip_frame``,
    defaults in :func:`calibkit.urdf.urdf_chain`). A :class:`Robot` is returned as is."""
    if isinstance(name_or_path, Robot):
        return name_or_path
    s = str(name_or_path)
    if s.lower().endswith(".urdf"):
        return urdf_robot(s, base=base_frame, tip=tip_frame)
    if base_frame is not None or tip_frame is not None:
        raise InputError(
            "--base-frame and --tip-frame choose the chain of a URDF --robot (FILE.urdf)"
        )
    lib = _library() / f"{s.lower()}.yaml"
    if "/" not in s and not s.endswith((".yaml", ".yml", ".csv")):
        if not lib.is_file():
            raise InputError(
                f"unknown robot {s!r}; shipped robots: {', '.join(robot_names())} (or give a table file or a URDF)"
            )
        with resources.as_file(lib) as p:
            return Robot(load_robot_table(p))
    return Robot(load_robot_table(s))


# --------------------------------------------------------------------------- robot (pinocchio)


class Robot:
    """A kinematic chain built from a :class:`RobotTable` as a pinocchio model.

    Frames: ``ee`` (flange) and, if the table has a tool, ``tool``.
    """

    def __init__(self, table: RobotTable) -> None:
        self.table = table
        self._pin: Any = None
        self._lock = threading.Lock()
        self._local = threading.local()  # one pinocchio Data per thread (Model is shared)

    @property
    def name(self) -> str:
        return self.table.name

    @property
    def n_joints(self) -> int:
        return self.table.n_joints

    # -------------------------------------------------------------- model construction

    def _placements(self) -> tuple[list[np.ndarray], np.ndarray]:
        """Joint placements (each relative to its parent joint) and the ee placement in the last joint."""
        t = self.table
        P = []
        if t.convention == "mdh":
            for i, j in enumerate(t.joints):
                M = mdh_link(j.a, j.alpha, j.d, j.theta_offset)
                P.append(t.T_base_link0 @ M if i == 0 else M)
            ee = t.T_flange
        else:
            fixed = [dh_link(j.a, j.alpha, j.d, j.theta_offset) for j in t.joints]
            P = [t.T_base_link0, *fixed[:-1]]
            ee = fixed[-1] @ t.T_flange
        return P, ee

    @property
    def model(self) -> Any:
        """The pinocchio ``Model`` (built on first use)."""
        return self._build()[0]

    def _build(self) -> tuple[Any, Any, int, int | None]:
        """The shared pinocchio ``Model`` (built once), this thread's ``Data``, the frame ids
        of ``ee`` and ``tool``. pinocchio's rule: one Model, one Data per thread."""
        with self._lock:
            if self._pin is None:
                self._pin = self._make_model()
        model, ee_id, tool_id = self._pin
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = model.createData()
        return model, data, ee_id, tool_id

    def _make_model(self) -> tuple[Any, int, int | None]:
        """The pinocchio model of the table: revolute-z / prismatic-z joints at the
        convention's placements, frames ``ee`` (flange) and ``tool``."""
        import pinocchio as pin

        model = pin.Model()
        model.name = self.table.name
        placements, ee = self._placements()
        parent = 0
        big = 1e10
        for j, M in zip(self.table.joints, placements, strict=True):
            jm = pin.JointModelRZ() if j.type == "revolute" else pin.JointModelPZ()
            lo = np.array([-big if j.lower is None else j.lower])
            hi = np.array([big if j.upper is None else j.upper])
            parent = model.addJoint(
                parent, jm, pin.SE3(M), j.name, np.array([big]), np.array([big]), lo, hi
            )
        ee_id = model.addFrame(
            pin.Frame("ee", parent, 0, pin.SE3(ee), pin.FrameType.OP_FRAME), False
        )
        tool_id = None
        if self.table.T_ee_tool is not None:
            tool_id = model.addFrame(
                pin.Frame(
                    "tool",
                    parent,
                    ee_id,
                    pin.SE3(ee @ self.table.T_ee_tool),
                    pin.FrameType.OP_FRAME,
                ),
                False,
            )
        return model, ee_id, tool_id

    def _frame_id(self, frame: str) -> int:
        _, _, ee_id, tool_id = self._build()
        if frame == "ee":
            return int(ee_id)
        if frame == "tool":
            if tool_id is None:
                raise InputError(
                    f"robot {self.name!r} has no tool transform; add 'tool:' to its table"
                )
            return int(tool_id)
        raise InputError(f"unknown frame {frame!r}; use 'ee' (flange) or 'tool'")

    # -------------------------------------------------------------- joint values

    @functools.cached_property
    def _joint_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per joint: the magnitude beyond which a value is a unit error (a full turn, or
        the table's wider limits, for revolute; MAX_PRISMATIC_M for prismatic) and the
        limits with their 1e-12 tolerance."""
        reach = np.array([
            MAX_PRISMATIC_M if j.type == "prismatic"
            else max(2 * np.pi, abs(j.lower or 0.0), abs(j.upper or 0.0)) + 1e-9
            for j in self.table.joints
        ])  # fmt: skip
        lo = np.array([-np.inf if j.lower is None else j.lower - 1e-12 for j in self.table.joints])
        hi = np.array([np.inf if j.upper is None else j.upper + 1e-12 for j in self.table.joints])
        return reach, lo, hi

    def read_joint_log(self, path: str | Path) -> JointLog:
        """A controller's joint log (:func:`read_joints_csv`, checked against this
        robot's joint count and types) with its values as the table reads them (the
        table's ``controller`` block applied)."""
        log = read_joints_csv(
            path, n_joints=self.n_joints, types=[j.type for j in self.table.joints]
        )
        return JointLog(self.table.table_joints(log.q), log.ids, log.source)

    def check_joints(
        self, q: npt.ArrayLike, *, check_limits: bool = True, source: str | None = None
    ) -> np.ndarray:
        """Validate joint values (n,) or (m, n) in SI units; raise naming the joint that is off."""
        qa = np.asarray(q, dtype=float)
        pre = f"{source}: " if source else ""
        if qa.shape[-1:] != (self.n_joints,):
            raise InputError(
                f"{pre}robot {self.name!r} has {self.n_joints} joints, got {qa.shape[-1] if qa.ndim else 1} joint values"
            )
        if not np.all(np.isfinite(qa)):
            raise InputError(f"{pre}joint values contain NaN or infinite values")
        Q = qa.reshape(-1, self.n_joints)
        reach, lo, hi = self._joint_bounds
        A = np.abs(Q)
        if not (np.any(A > reach) or (check_limits and (np.any(Q < lo) or np.any(Q > hi)))):
            return qa  # the common case, checked at once; the loops below name the culprit
        for k, j in enumerate(self.table.joints):
            # Beyond a full turn (or the table's own wider limits) a revolute value is degrees
            # given as radians: 90 "rad" is 14 turns. With --no-limits the user says the
            # values are deliberate (published FK test vectors): a warning, not an error.
            reach = max(2 * np.pi, abs(j.lower or 0.0), abs(j.upper or 0.0)) + 1e-9
            if j.type == "prismatic" and np.any(np.abs(Q[:, k]) > MAX_PRISMATIC_M):
                r = int(np.argmax(np.abs(Q[:, k]) > MAX_PRISMATIC_M))
                raise InputError(
                    f"{pre}{j.name} = {Q[r, k]:.4g} m: a prismatic joint this long is millimetres given as "
                    "metres (prismatic joints are in m)"
                )
            if j.type == "revolute" and np.any(np.abs(Q[:, k]) > reach):
                r = int(np.argmax(np.abs(Q[:, k]) > reach))
                row = f"row {r + 1}: " if qa.ndim > 1 else ""
                msg = (
                    f"{pre}{row}{j.name} = {Q[r, k]:.4g} rad is more than a full turn: these look like "
                    "degrees (give --deg, or q1_deg… columns); revolute joints are in radians"
                )
                if check_limits:
                    raise InputError(msg)
                warnings.warn(msg + "; used as given (--no-limits)", CalibkitWarning, stacklevel=2)
        if check_limits:
            Q = qa.reshape(-1, self.n_joints)
            for k, j in enumerate(self.table.joints):
                lo = -np.inf if j.lower is None else j.lower
                hi = np.inf if j.upper is None else j.upper
                bad = np.nonzero((Q[:, k] < lo - 1e-12) | (Q[:, k] > hi + 1e-12))[0]
                if bad.size:
                    unit, s = ("deg", 180 / np.pi) if j.type == "revolute" else ("mm", 1000.0)
                    row = f"row {bad[0] + 1}: " if qa.ndim > 1 else ""
                    raise InputError(
                        f"{pre}{row}{j.name} = {Q[bad[0], k] * s:.4g} {unit} is outside its limits "
                        f"[{lo * s:.4g}, {hi * s:.4g}] {unit} (pass --no-limits / check_limits=False to allow)"
                    )
        return qa

    # -------------------------------------------------------------- kinematics

    def fk(self, q: npt.ArrayLike, *, frame: str = "ee", check_limits: bool = True) -> np.ndarray:
        """``T_base_ee`` (or ``T_base_tool``) for one configuration, via pinocchio.

        Parameters
        ----------
        q : array-like, shape (n_joints,)
            Joint values, rad (revolute) / m (prismatic).
        """
        import pinocchio as pin

        qa = self.check_joints(q, check_limits=check_limits)
        model, data, _, _ = self._build()
        fid = self._frame_id(frame)
        pin.forwardKinematics(model, data, qa)
        return np.array(pin.updateFramePlacement(model, data, fid).homogeneous)

    def fk_many(
        self, Q: npt.ArrayLike, *, frame: str = "ee", check_limits: bool = True
    ) -> np.ndarray:
        """``T_base_ee`` for many configurations (m, n_joints) → (m, 4, 4).

        Batched numpy products over the pinocchio model's joint placements (the
        same numbers pinocchio's ``forwardKinematics`` uses, one configuration
        at a time); about 100x faster than looping over :meth:`fk`.
        """
        Qa = np.atleast_2d(self.check_joints(Q, check_limits=check_limits))
        model, _, _, _ = self._build()
        fid = self._frame_id(frame)
        m = Qa.shape[0]
        # The top 3 rows of every configuration's transform stacked into one (3m, 4)
        # array: a fixed joint placement is one matrix product (BLAS) for all of them, and
        # the joint's own motion (a rotation about, or a slide along, its local z) mixes
        # columns 0 and 1 (or adds column 2 to column 3) — a few vector operations.
        C = np.repeat(np.cos(Qa), 3, axis=0)  # (3m, n): one value per row of each config
        S = np.repeat(np.sin(Qa), 3, axis=0)
        T = np.zeros((m, 3, 4))
        T[:, 0, 0] = T[:, 1, 1] = T[:, 2, 2] = 1.0
        T2 = T.reshape(3 * m, 4)
        for k, j in enumerate(self.table.joints):
            T2 = T2 @ np.asarray(model.jointPlacements[k + 1].homogeneous)
            if j.type == "revolute":
                c, s = C[:, k], S[:, k]
                c0, c1 = T2[:, 0].copy(), T2[:, 1].copy()
                T2[:, 0] = c * c0 + s * c1
                T2[:, 1] = c * c1 - s * c0
            else:
                T2[:, 3] += np.repeat(Qa[:, k], 3) * T2[:, 2]
        out = np.empty((m, 4, 4))
        out[:, :3] = (T2 @ np.asarray(model.frames[fid].placement.homogeneous)).reshape(m, 3, 4)
        out[:, 3] = (0.0, 0.0, 0.0, 1.0)
        return out

    def jacobian(
        self,
        q: npt.ArrayLike,
        *,
        frame: str = "ee",
        reference: str = "local_world_aligned",
        check_limits: bool = True,
    ) -> np.ndarray:
        """Geometric Jacobian (6, n_joints) of ``frame``: rows ``[v (m/s); ω (rad/s)]``.

        ``reference``: ``world`` (spatial, base frame), ``local`` (the frame's own
        axes) or ``local_world_aligned`` (frame origin, base-frame axes).
        """
        import pinocchio as pin

        refs = {
            "world": pin.ReferenceFrame.WORLD,
            "local": pin.ReferenceFrame.LOCAL,
            "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        }
        if reference not in refs:
            raise InputError(f"unknown reference {reference!r}; use {', '.join(refs)}")
        qa = self.check_joints(q, check_limits=check_limits)
        model, data, _, _ = self._build()
        return np.array(
            pin.computeFrameJacobian(model, data, qa, self._frame_id(frame), refs[reference])
        )

    def ik(
        self,
        T_target: npt.ArrayLike,
        q0: npt.ArrayLike,
        *,
        frame: str = "ee",
        tol_m: float = 1e-7,
        tol_rad: float = 1e-7,
        max_iter: int = 300,
        damping: float = 1e-3,
    ) -> np.ndarray | None:
        """Joint values putting ``frame`` at ``T_target`` (base frame), by damped least
        squares on the SE(3) log error from ``q0``, within the joint limits; None when it
        does not converge (unreachable, or a poor start: try other starts)."""
        import pinocchio as pin

        Tt = pin.SE3(np.asarray(T_target, dtype=float))
        model, data, _, _ = self._build()
        fid = self._frame_id(frame)
        lo, hi = self._limits()
        q = np.clip(np.asarray(q0, dtype=float).copy(), lo, hi)
        for _ in range(max_iter):
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[fid].actInv(Tt)).vector  # error in the frame's own axes
            if np.linalg.norm(err[:3]) < tol_m and np.linalg.norm(err[3:]) < tol_rad:
                wrapped = np.where(self._revolute, (q + np.pi) % (2 * np.pi) - np.pi, q)
                return np.where((wrapped >= lo) & (wrapped <= hi), wrapped, q)
            J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
            dq = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), err)
            step = float(np.abs(dq).max())
            if step > 0.5:  # keep each step in the region where the linearisation holds
                dq *= 0.5 / step
            q = np.clip(q + dq, lo, hi)
        return None

    @property
    def _revolute(self) -> np.ndarray:
        return np.array([j.type == "revolute" for j in self.table.joints])

    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint values (±2π, or ±1 m for prismatic, where unlimited)."""
        lo = [
            (-2 * np.pi if j.type == "revolute" else -1.0) if j.lower is None else j.lower
            for j in self.table.joints
        ]
        hi = [
            (2 * np.pi if j.type == "revolute" else 1.0) if j.upper is None else j.upper
            for j in self.table.joints
        ]
        return np.array(lo), np.array(hi)

    def reach_m(self, rng: np.random.Generator | None = None, n: int = 2000) -> float:
        """The farthest the flange gets from the base origin over random configurations, m."""
        rng = rng or np.random.default_rng(0)
        T = self.fk_many(self.random_configurations(n, rng), check_limits=False)
        return float(np.linalg.norm(T[:, :3, 3], axis=1).max())

    def random_configurations(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform joint values within the limits (±π, or ±1 m for prismatic, where unlimited)."""
        lo = np.array(
            [
                (-np.pi if j.type == "revolute" else -1.0) if j.lower is None else j.lower
                for j in self.table.joints
            ]
        )
        hi = np.array(
            [
                (np.pi if j.type == "revolute" else 1.0) if j.upper is None else j.upper
                for j in self.table.joints
            ]
        )
        return rng.uniform(lo, hi, size=(n, self.n_joints))


# --------------------------------------------------------------------------- joint logs


@dataclass(frozen=True)
class JointLog:
    """Joint values per station, SI units, with optional ids."""

    q: np.ndarray  # (n_stations, n_joints) rad / m
    ids: tuple[str, ...] | None
    source: str = ""


def read_joints_csv(
    path: str | Path, *, n_joints: int | None = None, types: Sequence[str] | None = None
) -> JointLog:
    """Read a joint table: columns ``q1_deg … qN_deg`` or ``q1_rad … qN_rad`` (prismatic
    joints ``qK_m`` / ``qK_mm``), optional ``id``. With the robot's joint ``types``, an
    angle unit on a prismatic joint (or a length unit on a revolute one) is refused."""
    from calibkit.io import read_csv_table

    table = read_csv_table(path)
    src = table.source
    qcols: dict[int, tuple[str, float]] = {}
    units = {"deg": np.pi / 180, "rad": 1.0, "m": 1.0, "mm": 1e-3}
    for h in table.header:
        m = re.match(r"^q(\d+)(?:_(deg|rad|m|mm))?$", h)
        if m:
            if m.group(2) is None:
                raise InputError(
                    f"{src}: column {h} does not state its unit; name it {h}_deg or {h}_rad"
                )
            qcols[int(m.group(1))] = (h, units[m.group(2)])
    if not qcols:
        raise InputError(
            f"{src}: no joint columns q1_deg … (or q1_rad …); found: {', '.join(table.header)}"
        )
    idx = sorted(qcols)
    if idx != list(range(1, len(idx) + 1)):
        raise InputError(
            f"{src}: joint columns must be q1 … qN without gaps; found {[qcols[i][0] for i in idx]}"
        )
    if n_joints is not None and len(idx) != n_joints:
        raise InputError(f"{src}: {len(idx)} joint columns, the robot has {n_joints} joints")
    for i, kind in zip(idx, types or (), strict=False):
        col = qcols[i][0]
        angle = col.endswith(("_deg", "_rad"))
        if (kind == "prismatic") == angle:
            need = f"q{i}_mm or q{i}_m" if kind == "prismatic" else f"q{i}_deg or q{i}_rad"
            raise InputError(f"{src}: column {col}: joint {i} is {kind}; its column is {need}")
    if not table.rows:
        raise InputError(f"{src}: no rows under the header")
    q = table.floats([qcols[i][0] for i in idx]) * np.array([qcols[i][1] for i in idx])
    ids = tuple(table.column("id")) if "id" in table.header else None
    if ids is not None:
        first: dict[str, int] = {}
        for k, line in zip(ids, table.lines, strict=True):
            if k in first:
                raise InputError(f"{src}: line {line}: id {k!r} repeats line {first[k]}")
            first[k] = line
    return JointLog(q=q, ids=ids, source=src)


# --------------------------------------------------------------------------- URDF comparison


@dataclass(frozen=True)
class UrdfComparison:
    """Result of comparing a table's FK with a URDF's, after estimating the constant offsets.

    ``T_urdfbase_base`` and ``T_ee_tip`` satisfy ``FK_urdf(q) ≈ T_urdfbase_base · T_base_ee(q) · T_ee_tip``.
    """

    urdf: str
    base_link: str
    tip_link: str
    n_configurations: int
    T_urdfbase_base: np.ndarray
    T_ee_tip: np.ndarray
    max_position_error_m: float
    max_rotation_error_rad: float
    joint_names: tuple[str, ...]
    #: right angles the URDF printed rounded; the ``*_exact`` errors read them exactly
    rounded: Any = None
    max_position_error_exact_m: float | None = None
    max_rotation_error_exact_rad: float | None = None

    def passed(self, *, position_tol_m: float = 1e-6, rotation_tol_rad: float = 1e-6) -> bool:
        """Within the tolerances against the file as printed, or against its exact right
        angles when the file rounded them (:meth:`explained_by_rounding`)."""
        return (
            self.max_position_error_m <= position_tol_m
            and self.max_rotation_error_rad <= rotation_tol_rad
        ) or self.explained_by_rounding(
            position_tol_m=position_tol_m, rotation_tol_rad=rotation_tol_rad
        )

    def explained_by_rounding(
        self, *, position_tol_m: float = 1e-6, rotation_tol_rad: float = 1e-6
    ) -> bool:
        """Whether the table matches the URDF once its rounded right angles are exact."""
        return (
            self.rounded is not None
            and self.rounded.count > 0
            and self.max_position_error_exact_m is not None
            and self.max_rotation_error_exact_rad is not None
            and self.max_position_error_exact_m <= position_tol_m
            and self.max_rotation_error_exact_rad <= rotation_tol_rad
        )


def check_urdf(path: Path) -> None:
    """See :func:`calibkit.urdf.check_urdf` (kept here for calibkit 0.1 callers)."""
    from calibkit.urdf import check_urdf as _check

    _check(path)


def compare_with_urdf(
    robot: Robot,
    urdf: str | Path,
    *,
    base_link: str | None = None,
    tip_link: str | None = None,
    n: int = 200,
    rng: np.random.Generator,
) -> UrdfComparison:
    """Compare ``robot``'s forward kinematics with a URDF's over ``n`` random configurations.

    The URDF's chain is read as :func:`calibkit.urdf.urdf_chain` reads it (joints that do
    not move ``tip_link`` locked, continuous joints one variable each, links looked up as
    links even where a joint has the same name). The constant base and tip offsets between
    the two frame choices are estimated in closed form (rotation axes aligned by SVD,
    translations by linear least squares), then the worst residual is reported — against
    the file's angles as printed and, when the file printed right angles rounded, against
    the exact angles too (:attr:`UrdfComparison.rounded`).
    """
    from calibkit.urdf import urdf_chain

    chain = urdf_chain(urdf, base=base_link, tip=tip_link)
    if chain.n_joints != robot.n_joints:
        raise InputError(
            f"{urdf}: the chain {chain.base} -> {chain.tip} has {chain.n_joints} joints "
            f"({', '.join(chain.joint_names)}), robot {robot.name!r} has {robot.n_joints}"
        )
    Q = robot.random_configurations(n, rng)
    D = robot.fk_many(Q, check_limits=False)
    exact = _offsets_and_error(chain.fk_many(Q), D)
    written = (
        _offsets_and_error(chain.as_written().fk_many(Q), D) if chain.rounding.count else exact
    )
    A, B, pos_m, rot_rad = written
    return UrdfComparison(
        urdf=str(urdf),
        base_link=chain.base,
        tip_link=chain.tip,
        n_configurations=n,
        T_urdfbase_base=A,
        T_ee_tip=B,
        max_position_error_m=pos_m,
        max_rotation_error_rad=rot_rad,
        joint_names=chain.joint_names,
        rounded=chain.rounding,
        max_position_error_exact_m=exact[2],
        max_rotation_error_exact_rad=exact[3],
    )


def _offsets_and_error(U: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The constant transforms A, B with U_k ≈ A D_k B (two frame choices of one chain),
    and the largest position (m) and rotation (rad) residual."""
    from calibkit.geometry import (
        average_transforms,
        invert_transform,
        make_transform,
        rotvec_from_matrix,
        transform_distance,
    )

    # Relative motions about configuration 0: U_k U_0⁻¹ = A (D_k D_0⁻¹) A⁻¹.
    dU = U[1:] @ invert_transform(U[0])
    dD = D[1:] @ invert_transform(D[0])
    ru, rd = rotvec_from_matrix(dU[:, :3, :3]), rotvec_from_matrix(dD[:, :3, :3])
    good = (np.linalg.norm(rd, axis=1) > 0.1) & (np.linalg.norm(rd, axis=1) < np.pi - 0.1)
    if good.sum() < 2:
        raise InputError(
            "not enough distinct random configurations to estimate the frame offsets; raise n"
        )
    H = rd[good].T @ ru[good]
    Us, _, Vt = np.linalg.svd(H)
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ Us.T))])
    R_A = Vt.T @ S @ Us.T
    Amat = np.concatenate([np.eye(3) - dU[k, :3, :3] for k in np.nonzero(good)[0]])
    bvec = np.concatenate([dU[k, :3, 3] - R_A @ dD[k, :3, 3] for k in np.nonzero(good)[0]])
    t_A = np.linalg.lstsq(Amat, bvec, rcond=None)[0]
    A = make_transform(R_A, t_A)
    B = average_transforms(invert_transform(D) @ invert_transform(A) @ U)
    pos_mm, rot_deg = transform_distance(U, A @ D @ B)
    return A, B, float(np.max(pos_mm)) / 1000.0, float(np.deg2rad(np.max(rot_deg)))


# --------------------------------------------------------------------------- URDF → table


@dataclass(frozen=True)
class DhProof:
    """How well a table reproduces its URDF: the largest position (m) and rotation (rad)
    difference of ``T_base_tip`` over ``n`` random configurations."""

    n: int
    max_position_m: float
    max_rotation_rad: float


def table_from_urdf(
    chain: Any,
    *,
    convention: str = "mdh",
    n_check: int = 1000,
    rng: np.random.Generator | None = None,
    name: str | None = None,
) -> tuple[RobotTable, DhProof]:
    """The DH (``dh``) or modified-DH (``mdh``) table of ``chain`` with its fixed base
    and flange transforms, and the proof: FK of the table against the URDF over
    ``n_check`` random configurations (within the joint limits, ±π where unlimited)."""
    from calibkit.urdf import mdh_parameters

    params, T_base_link0, T_flange = mdh_parameters(chain)
    joints = [
        Joint(
            chain.joint_names[i],
            a,
            alpha,
            d,
            theta,
            chain.joint_types[i],
            chain.lower[i],
            chain.upper[i],
        )
        for i, (a, alpha, d, theta) in enumerate(params)
    ]
    table = RobotTable(
        name=name or chain.name,
        convention="mdh",
        joints=tuple(joints),
        T_base_link0=T_base_link0,
        T_flange=T_flange,
        source=f"derived from {Path(chain.path).name} ({chain.base} → {chain.tip}) by calibkit robot convert",
    )
    if convention == "dh":
        table = table.to_dh()
    elif convention != "mdh":
        raise InputError(f"unknown convention {convention!r}; use dh or mdh")
    return table, prove(table, chain, n=n_check, rng=rng)


def _sample(chain: Any, n: int, rng: np.random.Generator) -> np.ndarray:
    lo = np.array(
        [
            (-np.pi if t == "revolute" else -0.5) if v is None else v
            for v, t in zip(chain.lower, chain.joint_types, strict=True)
        ]
    )
    hi = np.array(
        [
            (np.pi if t == "revolute" else 0.5) if v is None else v
            for v, t in zip(chain.upper, chain.joint_types, strict=True)
        ]
    )
    return rng.uniform(lo, hi, size=(n, chain.n_joints))


def prove(
    table: Any, chain: Any, *, n: int = 1000, rng: np.random.Generator | None = None
) -> DhProof:
    """Largest FK difference between ``table`` and ``chain`` over ``n`` configurations."""
    rng = rng if rng is not None else np.random.default_rng(0)
    Q = _sample(chain, n, rng)
    A = Robot(table).fk_many(Q, check_limits=False)
    B = chain.fk_many(Q)
    dp = float(np.linalg.norm(A[:, :3, 3] - B[:, :3, 3], axis=1).max())
    R = np.swapaxes(A[:, :3, :3], 1, 2) @ B[:, :3, :3]
    v = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], 1)
    ang = np.arctan2(0.5 * np.linalg.norm(v, axis=1), (np.trace(R, axis1=1, axis2=2) - 1) / 2)
    return DhProof(n, dp, float(ang.max()))  # arctan2: precise for small angles


def urdf_robot(
    path: str | os.PathLike[str], *, base: str | None = None, tip: str | None = None
) -> Any:
    """A :class:`~calibkit.kinematics.Robot` for the chain of a URDF (through its
    modified-DH table, proved to 1e-9 m / 1e-9 rad over 200 configurations)."""
    from calibkit.urdf import urdf_chain

    chain = urdf_chain(path, base=base, tip=tip)
    table, proof = table_from_urdf(chain, n_check=200)
    if proof.max_position_m > 1e-9 or proof.max_rotation_rad > 1e-9:
        raise InputError(
            f"{path}: the chain {chain.base} → {chain.tip} has no exact DH form "
            f"(off by {proof.max_position_m * 1000:.3g} mm / {np.degrees(proof.max_rotation_rad):.3g}°); please report this URDF"
        )
    rounding_note(chain, table)
    return Robot(table)


def rounding_note(chain: Any, table: RobotTable, *, n: int = 200) -> DhProof | None:
    """When ``chain``'s URDF printed right angles rounded, warn that they were read exact,
    with the largest FK difference of ``table`` against the file as printed; that proof."""
    if not chain.rounding.count:
        return None
    p = prove(table, chain.as_written(), n=n)
    if p.max_position_m <= 1e-9 and p.max_rotation_rad <= 1e-9:
        return p  # printed to enough digits that the snap changes nothing
    warnings.warn(
        f"{chain.path}: {chain.rounding.describe()}; against the angles as printed the "
        f"chain differs by at most {p.max_position_m * 1000:.3g} mm / "
        f"{np.degrees(p.max_rotation_rad):.2g}°",
        CalibkitWarning,
        stacklevel=2,
    )
    return p
