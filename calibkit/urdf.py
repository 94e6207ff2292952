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

__all__ = [
    "MAX_CHAIN_JOINTS",
    "MAX_URDF_JOINTS",
    "Rounding",
    "UrdfChain",
    "UrdfText",
    "check_urdf",
    "mdh_parameters",
    "read_urdf",
    "table_to_urdf",
    "urdf_chain",
]

#: Tip links tried, in order, when none is named.
TIP_NAMES = ("tool0", "flange", "ee_link", "link_eef", "end_effector", "panda_link8", "link8")
#: Joints (fixed ones too) a URDF may hold: a larger file is refused before pinocchio
#: builds it (10 000 joints crash its parser, 2 000 exhaust a gigabyte). A humanoid with
#: hands has about 100.
MAX_URDF_JOINTS = 1000
#: Moving joints a serial chain between the base and tip links may have.
MAX_CHAIN_JOINTS = 256
#: Largest |xyz| (m) and |rpy| (rad) of an origin: beyond, not a robot (and overflows).
MAX_ORIGIN = 1e4
#: pinocchio's joint models that are one revolute or one prismatic degree of freedom.
_REVOLUTE = {
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned",
}  # fmt: skip
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class Rounding:
    """Right angles a URDF printed rounded (``1.5708``, ``3.1416``): each origin angle that
    is a multiple of π/2 rounded to the decimals it is printed with is read as that exact
    multiple. ``count`` angles were snapped, the largest by ``max_rad``."""

    count: int = 0
    max_rad: float = 0.0
    fewest_decimals: int | None = None

    def describe(self) -> str:
        if not self.count:
            return ""
        return (
            f"{self.count} right angle(s) printed rounded (to {self.fewest_decimals} decimals) "
            f"read as exact multiples of 90° (largest correction {self.max_rad:.2g} rad)"
        )


@dataclass(frozen=True)
class UrdfText:
    """A checked URDF: its text as written, the text with rounded right angles snapped
    (:class:`Rounding`), and its mimic joints (name → (joint it follows, multiplier, offset))."""

    path: Path
    written: str
    snapped: str
    rounding: Rounding
    mimic: dict[str, tuple[str, float, float]]


def _snap_angle(token: str) -> tuple[float, int] | None:
    """The multiple of π/2 that ``token`` is, printed to its own decimals, and those
    decimals; else None."""
    t = token.strip()
    if "e" in t.lower() or "." not in t:
        return None
    decimals = len(t.split(".", 1)[1])
    v = float(t)
    k = round(v / (np.pi / 2))
    exact = k * (np.pi / 2)
    if k == 0 or exact == v or decimals > 15:
        return None
    return (exact, decimals) if float(f"{exact:.{decimals}f}") == v else None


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
    #: right angles the file printed rounded, snapped before the model was built
    rounding: Rounding = Rounding()

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def as_written(self) -> UrdfChain:
        """The same chain with the file's angles exactly as printed (no snapping)."""
        if not self.rounding.count:
            return self
        return urdf_chain(self.path, base=self.base, tip=self.tip, as_written=True)

    def local_axes(self) -> np.ndarray:
        """Each joint's unit axis in its own frame (n, 3), from pinocchio's joint model."""
        out = np.zeros((self.n_joints, 3))
        for k in range(self.n_joints):
            j = self.model.joints[k + 1]
            sn = j.shortname()
            if sn.endswith(("X", "Y", "Z")) and "Unaligned" not in sn:
                out[k, "XYZ".index(sn[-1])] = 1.0
            else:
                out[k] = np.asarray(j.extract().axis, float)
        return out / np.linalg.norm(out, axis=1, keepdims=True)

    def _world(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World transforms of every joint frame (m, n + 1, 4, 4; index 0 the universe) at
        configurations ``Q`` (m, n), by batched numpy products over the model's joint
        placements (pinocchio's data for a long chain costs megabytes per joint), and the
        joint axes (n, 3) in the joint frames."""
        model = self.model
        Q = np.atleast_2d(np.asarray(Q, float))
        m, n = Q.shape
        axes = self.local_axes()
        W = np.empty((m, n + 1, 4, 4))
        W[:, 0] = np.eye(4)
        for k in range(n):
            jid = k + 1
            parent = int(model.parents[jid])
            P = W[:, parent] @ np.asarray(model.jointPlacements[jid].homogeneous)
            M = np.tile(np.eye(4), (m, 1, 1))
            a = axes[k]
            if self.joint_types[k] == "revolute":
                c, s = np.cos(Q[:, k]), np.sin(Q[:, k])
                K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
                M[:, :3, :3] += s[:, None, None] * K + (1 - c)[:, None, None] * (K @ K)
            else:
                M[:, :3, 3] = Q[:, k : k + 1] * a
            W[:, jid] = P @ M
        return W, axes

    def _frames(self, W: np.ndarray, link: str) -> np.ndarray:
        f = self.model.frames[self.frame_id(link)]
        return W[:, int(f.parentJoint)] @ np.asarray(f.placement.homogeneous)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_base_tip`` at joint values ``q`` (4×4)."""
        return self.fk_many(np.asarray(q, float)[None])[0]

    def fk_many(self, Q: np.ndarray) -> np.ndarray:
        """``T_base_tip`` at each row of ``Q`` (m, n; rad / m) → (m, 4, 4)."""
        W, _ = self._world(Q)
        return np.linalg.solve(self._frames(W, self.base), self._frames(W, self.tip))

    def frame_id(self, link: str) -> int:
        """The BODY frame of ``link`` (a joint may share a link's name: URDF keeps them apart)."""
        return _body_id(self.model, link)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At the zero configuration, in the base frame: each joint's unit axis (n, 3), a
        point on it (n, 3) and the tip pose (4×4)."""
        W, local = self._world(np.zeros((1, self.n_joints)))
        T_base = self._frames(W, self.base)[0]
        inv = np.linalg.inv(T_base)
        Wb = inv @ W[0, 1:]  # joint frames in the base frame
        dirs = np.einsum("kij,kj->ki", Wb[:, :3, :3], local)
        points = Wb[:, :3, 3].copy()
        return dirs, points, inv @ self._frames(W, self.tip)[0]


def check_urdf(path: Path) -> None:
    """A URDF that pinocchio can read without surprises (see :func:`read_urdf`)."""
    read_urdf(path)


def read_urdf(path: str | os.PathLike[str]) -> UrdfText:
    """Read and check a URDF before pinocchio sees it: well-formed XML with a ``<robot>``
    root; every ``xyz``, ``rpy`` and joint limit a finite number of sane size (NaN, text or
    1e300 would otherwise reach the C++ parser, which prints to the terminal, may accept
    it, or overflows); every link and joint named; every moving joint's axis a direction;
    at most :data:`MAX_URDF_JOINTS` joints. Rounded right angles are snapped
    (:class:`Rounding`) in :attr:`UrdfText.snapped`."""
    import xml.etree.ElementTree as ET

    from calibkit.paths import read_text

    path = Path(path)
    text = read_text(path, what="URDF file", max_bytes=64 * 2**20)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"{path}: not a valid URDF (XML: {exc})") from None
    if root.tag != "robot":
        raise InputError(f"{path}: not a URDF (the root element is <{root.tag}>, not <robot>)")
    joints = root.findall("joint")
    if len(joints) > MAX_URDF_JOINTS:
        raise InputError(
            f"{path}: {len(joints)} joints; calibkit reads URDFs of at most {MAX_URDF_JOINTS}"
        )
    for el in [*root.findall("link"), *joints]:
        if not (el.get("name") or "").strip():
            raise InputError(f"{path}: a <{el.tag}> without a name; every link and joint needs one")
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
            bad = len(vals) != n or not np.isfinite(vals).all()
            huge = not bad and attr in ("xyz", "rpy") and max(map(abs, vals)) > MAX_ORIGIN
            if bad or huge:
                owner = el.get("name") or next(
                    (p.get("name") for p in root.iter() if el in list(p)), None
                )
                where = f" (in {owner})" if owner else ""
                what = (
                    f"must be {n} finite number(s)"
                    if bad
                    else f"is beyond any robot (|value| at most {MAX_ORIGIN:g} m or rad)"
                )
                raise InputError(f"{path}: <{el.tag} {attr}={raw!r}>{where} {what}")
    mimic: dict[str, tuple[str, float, float]] = {}
    for j in joints:
        name, kind = j.get("name", ""), j.get("type", "")
        ax = j.find("axis")
        if kind in ("revolute", "continuous", "prismatic") and ax is not None:
            v = [float(x) for x in ax.get("xyz", "1 0 0").split()]
            if np.linalg.norm(v) < 1e-12:
                raise InputError(f"{path}: joint {name} axis {ax.get('xyz')} has no direction")
        m = j.find("mimic")
        if m is not None:
            try:
                mult, off = float(m.get("multiplier", "1")), float(m.get("offset", "0"))
            except ValueError:
                raise InputError(
                    f"{path}: joint {name}: <mimic> multiplier/offset not numbers"
                ) from None
            mimic[name] = (m.get("joint", ""), mult, off)
    count, largest, fewest = 0, 0.0, None
    for o in root.iter("origin"):
        toks = o.get("rpy", "").split()
        snapped = [_snap_angle(t) for t in toks]
        if any(s is not None for s in snapped):
            for t, s in zip(toks, snapped, strict=True):
                if s is not None:
                    count += 1
                    largest = max(largest, abs(s[0] - float(t)))
                    fewest = s[1] if fewest is None else min(fewest, s[1])
            o.set(
                "rpy",
                " ".join(
                    repr(s[0]) if s is not None else t for t, s in zip(toks, snapped, strict=True)
                ),
            )
    snapped_text = ET.tostring(root, encoding="unicode") if count else text
    return UrdfText(path, text, snapped_text, Rounding(count, largest, fewest), mimic)


def _body_id(model: Any, link: str) -> int:
    import pinocchio as pin

    return int(model.getFrameId(link, pin.FrameType.BODY))


def _build_model(text: str, up: Path) -> Any:
    """pinocchio's model of a checked URDF text (its C++ complaints captured)."""
    import pinocchio as pin

    from calibkit.paths import native_stderr_captured

    try:
        with native_stderr_captured():
            return pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "parse error"
        raise InputError(f"{up}: cannot read URDF: {first}") from None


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
    path: str | os.PathLike[str],
    *,
    base: str | None = None,
    tip: str | None = None,
    as_written: bool = False,
) -> UrdfChain:
    """The chain of ``path`` from ``base`` (default: the root link) to ``tip`` (default:
    a link named like a flange — :data:`TIP_NAMES` — else the single leaf link, else an
    error listing the candidates). Rounded right angles are snapped (:class:`Rounding`)
    unless ``as_written``."""
    import pinocchio as pin

    up = Path(path)
    if not up.exists():
        raise InputError(f"{up}: URDF file not found")
    ut = read_urdf(up)  # refuses folders, FIFOs and devices, oversized files, bad XML and numbers
    full = _build_model(ut.written if as_written else ut.snapped, up)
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
    tip_joint = full.frames[_body_id(full, tip)].parentJoint
    base_joint = full.frames[_body_id(full, base)].parentJoint
    chain = [int(i) for i in full.supports[tip_joint] if int(i) != 0]
    below = {int(i) for i in full.supports[base_joint] if int(i) != 0}
    if base_joint and base_joint not in chain:
        raise InputError(f"{up}: {base} is not on the chain from the root to {tip}")
    moving = [i for i in chain if i not in below]
    if not moving:
        raise InputError(f"{up}: no joint moves {tip} relative to {base}")
    if len(moving) > MAX_CHAIN_JOINTS:
        raise InputError(
            f"{up}: the chain {base} -> {tip} has {len(moving)} moving joints; calibkit's "
            f"serial chains have at most {MAX_CHAIN_JOINTS}"
        )
    for i in moving:
        jn = str(full.names[i])
        if jn in ut.mimic:
            lead, mult, off = ut.mimic[jn]
            raise InputError(
                f"{up}: joint {jn} mimics {lead} (q = {mult:g}·{lead} + {off:g}) on the chain "
                f"{base} -> {tip}: a DH table has one free variable per joint; calibkit does "
                "not represent mimic joints (give a --tip-frame before it, or remove the mimic)"
            )
    lock = [i for i in range(1, full.njoints) if i not in moving]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    types: list[str] = []
    names: list[str] = []
    lo: list[float | None] = []
    hi: list[float | None] = []
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        sn = j.shortname()
        if sn in _PRISMATIC:
            types.append("prismatic")
        elif sn in _REVOLUTE:
            types.append("revolute")
        else:
            short = sn.removeprefix("JointModel").lower()
            kind = {"freeflyer": "floating"}.get(short, short)
            raise InputError(
                f"{up}: joint {model.names[jid]} is {kind}: only revolute and prismatic joints "
                "form a DH chain"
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
        Rounding() if as_written else ut.rounding,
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
