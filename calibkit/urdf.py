"""Robots from URDF files: the serial chain between two links, read by pinocchio's URDF
parser (meshes are never opened), and its Denavit–Hartenberg table found and proved.

:func:`urdf_chain` reads the chain (base link → tip link; joints that do not move the
tip — fingers, a second arm — are locked at zero); :func:`mdh_parameters` finds its
modified-DH (Craig) rows and the fixed base and flange transforms the table cannot
absorb. :func:`calibkit.kinematics.table_from_urdf` makes the table and proves it (the
largest FK difference against the URDF over random configurations); any ``--robot
FILE.urdf`` goes through that table, so every command that takes a robot (``fk``,
``handeye --joints``, ``robot show|check``, ``synth handeye --robot``) takes a URDF.
This module depends on pinocchio and numpy only.

The construction, at the zero configuration, in the base frame (Craig, *Introduction to
Robotics*, §3.4): frame 0 has z along joint 1's axis, origin at the foot of the
perpendicular from the base origin; frame i (i < n) has z along axis i and x along the
common normal from axis i to axis i + 1 (through the point where the previous x meets
axis i when the axes are parallel, so that d_i = 0 there); frame n has its origin at the
foot of the perpendicular from the flange origin onto axis n and x as close to the
flange's x as the axis allows. Axes keep the URDF's directions, so joint values mean
what they mean in the URDF.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.errors import InputError

__all__ = ["UrdfChain", "check_urdf", "mdh_parameters", "table_to_urdf", "urdf_chain"]

#: Tip links tried, in order, when none is named.
TIP_NAMES = ("tool0", "flange", "ee_link", "link_eef", "end_effector", "panda_link8", "link8")


@dataclass(frozen=True, eq=False)
class UrdfChain:
    """The serial chain of a URDF between ``base`` and ``tip`` as a reduced pinocchio
    model (``model``; one configuration variable per joint except continuous joints,
    which pinocchio stores as cos, sin) and its joints' names, types and limits."""

    path: str
    name: str
    base: str
    tip: str
    model: Any
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]  # revolute | prismatic
    lower: tuple[float | None, ...]
    upper: tuple[float | None, ...]

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def pin_q(self, q: np.ndarray) -> np.ndarray:
        """pinocchio's configuration vector for joint values ``q`` (rad / m)."""
        out = np.empty(self.model.nq)
        for k, jid in enumerate(range(1, self.model.njoints)):
            j = self.model.joints[jid]
            if j.nq == 2:  # continuous: cos, sin
                out[j.idx_q : j.idx_q + 2] = (np.cos(q[k]), np.sin(q[k]))
            else:
                out[j.idx_q] = q[k]
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_base_tip`` at joint values ``q`` (4×4)."""
        import pinocchio as pin

        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.pin_q(np.asarray(q, float)))
        T_w_tip = np.array(data.oMf[self.model.getFrameId(self.tip)].homogeneous)
        T_w_base = np.array(data.oMf[self.model.getFrameId(self.base)].homogeneous)
        return np.linalg.solve(T_w_base, T_w_tip)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At the zero configuration, in the base frame: each joint's unit axis (n, 3), a
        point on it (n, 3) and the tip pose (4×4)."""
        import pinocchio as pin

        model = self.model
        data = model.createData()
        q0 = self.pin_q(np.zeros(self.n_joints))
        pin.computeJointJacobians(model, data, q0)
        pin.framesForwardKinematics(model, data, q0)
        T_w_base = np.array(data.oMf[model.getFrameId(self.base)].homogeneous)
        Rb, tb = T_w_base[:3, :3], T_w_base[:3, 3]
        dirs, points = [], []
        for k, jid in enumerate(range(1, model.njoints)):
            J = np.array(pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)).reshape(
                6, -1
            )
            col = J[:, model.joints[jid].idx_v]
            v, w = col[:3], col[3:]
            o = np.array(data.oMi[jid].translation)
            if self.joint_types[k] == "revolute":
                n = np.linalg.norm(w)
                w = w / n
                p = np.cross(w, v / n)  # the point of the axis closest to the world origin
            else:
                w = v / np.linalg.norm(v)
                p = o
            dirs.append(Rb.T @ w)
            points.append(Rb.T @ (p - tb))
        return np.array(dirs), np.array(points), self.fk(np.zeros(self.n_joints))


def check_urdf(path: Path) -> None:
    """A URDF that pinocchio can read without surprises: well-formed XML with a ``<robot>``
    root, and every ``xyz``, ``rpy`` and joint limit a finite number (NaN or text would
    otherwise reach the C++ parser, which prints to the terminal and may accept it)."""
    import xml.etree.ElementTree as ET

    from calibkit.paths import read_text

    text = read_text(path, what="URDF file", max_bytes=64 * 2**20)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"{path}: not a valid URDF (XML: {exc})") from None
    if root.tag != "robot":
        raise InputError(f"{path}: not a URDF (the root element is <{root.tag}>, not <robot>)")
    counts = {"xyz": 3, "rpy": 3, "lower": 1, "upper": 1, "effort": 1, "velocity": 1}
    for el in root.iter():
        for attr, n in counts.items():
            if attr not in el.attrib or el.tag == "mesh":
                continue
            raw = el.attrib[attr]
            try:
                vals = [float(v) for v in raw.split()]
            except ValueError:
                vals = []
            if len(vals) != n or not np.isfinite(vals).all():
                owner = el.get("name") or next(
                    (p.get("name") for p in root.iter() if el in list(p)), None
                )
                where = f" (in {owner})" if owner else ""
                raise InputError(
                    f"{path}: <{el.tag} {attr}={raw!r}>{where} must be {n} finite number(s)"
                )


def _leaf_links(model: Any) -> list[str]:
    """Body frames that no joint or body hangs from."""
    import pinocchio as pin

    frames = list(model.frames)
    parents = {int(f.parentFrame) for f in frames}
    return [
        f.name
        for i, f in enumerate(frames)
        if f.type == pin.FrameType.BODY and i not in parents and i != 0
    ]


def urdf_chain(
    path: str | os.PathLike[str], *, base: str | None = None, tip: str | None = None
) -> UrdfChain:
    """The chain of ``path`` from ``base`` (default: the root link) to ``tip`` (default:
    a link named like a flange — :data:`TIP_NAMES` — else the single leaf link, else an
    error listing the candidates)."""
    import pinocchio as pin

    from calibkit.paths import native_stderr_captured

    up = Path(path)
    if not up.exists():
        raise InputError(f"{up}: URDF file not found")
    check_urdf(up)  # refuses folders, FIFOs and devices, oversized files, bad XML and numbers
    try:
        with native_stderr_captured():
            full = pin.buildModelFromUrdf(str(up))
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "parse error"
        raise InputError(f"{up}: cannot read URDF: {first}") from None
    links = [f.name for f in full.frames if f.type == pin.FrameType.BODY]
    if base is None:
        base = links[0] if links else "universe"
    if tip is None:
        tip = next((c for c in TIP_NAMES if c in links), None)
        if tip is None:
            leaves = _leaf_links(full)
            if len(leaves) != 1:
                raise InputError(
                    f"{up}: cannot tell the flange link: give --tip-frame (leaf links: {', '.join(leaves) or 'none'})"
                )
            tip = leaves[0]
    for what, lk in (("--base-frame", base), ("--tip-frame", tip)):
        if lk not in links:
            raise InputError(f"{up}: {what} {lk}: no such link; links: {', '.join(links)}")
    tip_joint = full.frames[full.getFrameId(tip)].parentJoint
    base_joint = full.frames[full.getFrameId(base)].parentJoint
    chain = [int(i) for i in full.supports[tip_joint] if int(i) != 0]
    below = {int(i) for i in full.supports[base_joint] if int(i) != 0}
    if base_joint and base_joint not in chain:
        raise InputError(f"{up}: {base} is not on the chain from the root to {tip}")
    moving = [i for i in chain if i not in below]
    if not moving:
        raise InputError(f"{up}: no joint moves {tip} relative to {base}")
    lock = [i for i in range(1, full.njoints) if i not in moving]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    types: list[str] = []
    names: list[str] = []
    lo: list[float | None] = []
    hi: list[float | None] = []
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        sn = j.shortname()
        if "Prismatic" in sn or sn.startswith("JointModelP"):
            types.append("prismatic")
        elif "Revolute" in sn or sn.startswith("JointModelR"):
            types.append("revolute")
        else:
            raise InputError(
                f"{up}: joint {model.names[jid]} is a {sn}: only revolute and prismatic joints form a DH chain"
            )
        names.append(str(model.names[jid]))
        if j.nq == 2:  # continuous
            lo.append(None)
            hi.append(None)
        else:
            a, b = (
                float(model.lowerPositionLimit[j.idx_q]),
                float(model.upperPositionLimit[j.idx_q]),
            )
            ok = np.isfinite(a) and np.isfinite(b) and a < b and abs(a) < 1e9 and abs(b) < 1e9
            lo.append(a if ok else None)
            hi.append(b if ok else None)
    return UrdfChain(
        str(up),
        str(full.name or up.stem),
        base,
        tip,
        model,
        tuple(names),
        tuple(types),
        tuple(lo),
        tuple(hi),
    )


def _perp(v: np.ndarray, z: np.ndarray) -> np.ndarray | None:
    """``v`` without its component along unit ``z``, normalised; None when ``v`` ∥ ``z``."""
    u = v - (v @ z) * z
    n = np.linalg.norm(u)
    return u / n if n > 1e-9 else None


def _frame(x: np.ndarray, z: np.ndarray, o: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, o
    return T


def _mdh_frames(dirs: np.ndarray, pts: np.ndarray, T_tip: np.ndarray) -> list[np.ndarray]:
    """Frames 0..n of the modified convention at the zero configuration (base frame)."""
    n = len(dirs)
    z1 = dirs[0]
    o0 = pts[0] + (-pts[0] @ z1) * z1  # foot of the perpendicular from the base origin
    x0 = _perp(np.array([1.0, 0, 0]), z1)
    x0 = x0 if x0 is not None else _perp(np.array([0, 1.0, 0]), z1)
    assert x0 is not None
    frames = [_frame(x0, z1, o0)]
    for i in range(n):
        z = dirs[i]
        prev = frames[-1]
        x_prev, o_prev = prev[:3, 0], prev[:3, 3]
        meet = pts[i] + ((o_prev - pts[i]) @ z) * z  # where x_{i-1} meets axis i
        if i == n - 1:
            o = pts[i] + ((T_tip[:3, 3] - pts[i]) @ z) * z
            x = _perp(T_tip[:3, 0], z)
            if x is None:
                x = _perp(x_prev, z)
            assert x is not None
            frames.append(_frame(x, z, o))
            break
        zn, pn = dirs[i + 1], pts[i + 1]
        c = np.cross(z, zn)
        if np.linalg.norm(c) > 1e-9:  # skew or intersecting: the unique common normal
            A = np.array([[z @ z, -(z @ zn)], [z @ zn, -(zn @ zn)]])
            b = np.array([(pn - pts[i]) @ z, (pn - pts[i]) @ zn])
            s, t = np.linalg.solve(A, b)
            o, p_next = pts[i] + s * z, pn + t * zn
            gap = p_next - o
            if np.linalg.norm(gap) > 1e-9:
                x = gap / np.linalg.norm(gap)
            else:
                x = c / np.linalg.norm(c)
                if x @ x_prev < 0:
                    x = -x
        else:  # parallel: the normal through the point where x_{i-1} meets axis i
            o = meet
            x = _perp(pn - o, z)
            if x is None:  # coincident axes
                x = _perp(x_prev, z)
            assert x is not None
        frames.append(_frame(x, z, o))
    return frames


def mdh_parameters(
    chain: UrdfChain,
) -> tuple[list[tuple[float, float, float, float]], np.ndarray, np.ndarray]:
    """The modified-DH rows ``(a_{i-1}, α_{i-1}, d_i, θ_i at zero)`` of ``chain``, the
    base transform ``T_base_link0`` and the flange transform ``T_flange`` (frame n → tip).
    Each row is checked to reproduce its frame (a failure names the joint)."""
    dirs, pts, T_tip = chain.axes()
    F = _mdh_frames(dirs, pts, T_tip)
    rows = []
    for i in range(chain.n_joints):
        A, B = F[i], F[i + 1]
        xa, za, oa = A[:3, 0], A[:3, 2], A[:3, 3]
        xb, zb, ob = B[:3, 0], B[:3, 2], B[:3, 3]
        a = float((ob - oa) @ xa)
        alpha = float(np.arctan2(np.cross(za, zb) @ xa, za @ zb))
        d = float((ob - oa) @ zb)
        theta = float(np.arctan2(np.cross(xa, xb) @ zb, xa @ xb))
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        link = np.array(
            [
                [ct, -st, 0, a],
                [st * ca, ct * ca, -sa, -sa * d],
                [st * sa, ct * sa, ca, ca * d],
                [0, 0, 0, 1.0],
            ]
        )
        rest = A @ link - B
        if np.abs(rest).max() > 1e-7:
            raise InputError(
                f"{chain.path}: could not place DH frame {i + 1} (residual {np.abs(rest).max():.2e}); please report this URDF"
            )
        rows.append((a, alpha, d, theta))
    return rows, F[0], np.linalg.solve(F[-1], T_tip)


def table_to_urdf(table: Any, *, name: str | None = None) -> str:
    """A URDF of a robot table's serial chain (``base`` → ``link0`` … ``linkN`` →
    ``flange`` [→ ``tool``]): the table in the modified convention gives each joint's origin
    exactly (``RotX(α) TransX(a) RotZ(θ_offset) TransZ(d)``, axis z; the joint variable adds
    to θ or d), fixed joints carry the base, flange and tool transforms. Kinematics only (no
    inertia, no meshes); effort and velocity limits 0 (unknown)."""
    import xml.etree.ElementTree as ET

    from calibkit.geometry import euler_from_matrix

    def mdh_link(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
        """RotX(α) · TransX(a) · RotZ(θ) · TransZ(d) (the kinematics module's, without
        importing it: it imports this module)."""
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        return np.array([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -sa * d],
                         [st * sa, ct * sa, ca, ca * d], [0, 0, 0, 1.0]])  # fmt: skip

    t = table.to_mdh()
    robot = ET.Element("robot", name=name or t.name)

    def origin(el: ET.Element, T: np.ndarray) -> None:
        rpy = euler_from_matrix(T[:3, :3], "xyz", degrees=False)
        ET.SubElement(el, "origin", xyz=" ".join(f"{v:.17g}" for v in T[:3, 3]),
                      rpy=" ".join(f"{v:.17g}" for v in rpy))  # fmt: skip

    links = ["base", "link0", *[f"link{i + 1}" for i in range(len(t.joints))], "flange"]
    if t.T_ee_tool is not None:
        links.append("tool")
    for ln in links:
        ET.SubElement(robot, "link", name=ln)

    def joint(jname: str, kind: str, parent: str, child: str, T: np.ndarray, j: Any = None) -> None:
        el = ET.SubElement(robot, "joint", name=jname, type=kind)
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        origin(el, T)
        if j is not None:
            ET.SubElement(el, "axis", xyz="0 0 1")
            lim = {"effort": "0", "velocity": "0"}
            if j.lower is not None and j.upper is not None:
                lim |= {"lower": f"{j.lower:.17g}", "upper": f"{j.upper:.17g}"}
            ET.SubElement(el, "limit", attrib=lim)

    joint("base_to_link0", "fixed", "base", "link0", t.T_base_link0)
    for i, j in enumerate(t.joints):
        kind = (
            "prismatic"
            if j.type == "prismatic"
            else ("revolute" if j.lower is not None else "continuous")
        )
        joint(
            j.name, kind, f"link{i}", f"link{i + 1}", mdh_link(j.a, j.alpha, j.d, j.theta_offset), j
        )
    joint("flange_joint", "fixed", f"link{len(t.joints)}", "flange", t.T_flange)
    if t.T_ee_tool is not None:
        joint("tool_joint", "fixed", "flange", "tool", t.T_ee_tool)
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
