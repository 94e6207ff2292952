"""Hand-eye stations from time-stamped pose streams: a robot pose stream (T_base_ee, at the
controller's rate) and a board pose stream (T_cam_target, at the camera's rate) recorded
while the robot moves, on clocks that differ by an unknown offset.

1. **Clock offset**: the camera turns as the flange turns (eye-in-hand), or the board as
   the flange (eye-to-hand), so the *magnitudes* of the two angular rates are the same
   signal whatever X is; the offset is where their cross-correlation peaks (coarse grid,
   then a parabolic vertex), as ETH's hand_eye_calibration aligns its streams.
2. **Stations**: the still segments — where the flange's angular rate and speed stay below
   ``still_rad_s`` / ``still_m_s`` for at least ``min_still_s`` — each give one station, the
   board poses of the segment averaged and the robot pose interpolated at their times and
   averaged. Without still segments (``mode="all"``), every board pose whose time lies
   inside the robot stream is a station with the robot pose interpolated (slerp) at it,
   which needs the offset exactly and the motion slow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calibkit.errors import DegenerateError, InputError

__all__ = ["StreamStations", "estimate_stream_offset", "stations_from_streams"]


@dataclass(frozen=True)
class StreamStations:
    """What :func:`stations_from_streams` found: the stations, the clock offset used
    (``t_robot = t_camera + offset_s``), whether it was estimated, the peak correlation,
    and the time span of each station."""

    stations: tuple
    offset_s: float
    estimated: bool
    correlation: float
    spans_s: tuple[tuple[float, float], ...]
    mode: str


def _rates(t: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Midpoint times, angular-rate magnitude (rad/s) and speed (m/s) of a pose stream."""
    from calibkit.geometry import rotvec_from_matrix

    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise InputError(f"pose stream timestamps are not strictly increasing at sample {k}")
    dR = np.einsum("nji,njk->nik", T[:-1, :3, :3], T[1:, :3, :3])
    w = np.linalg.norm(rotvec_from_matrix(dR), axis=1) / dt
    v = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1) / dt
    return 0.5 * (t[1:] + t[:-1]), w, v


def estimate_stream_offset(
    t_robot: np.ndarray,
    T_robot: np.ndarray,
    t_cam: np.ndarray,
    T_cam: np.ndarray,
    *,
    search_s: float = 1.0,
) -> tuple[float, float]:
    """The offset ``t_robot = t_camera + offset`` (s) maximising the correlation of the two
    angular-rate magnitudes, and that correlation (module docstring, step 1)."""
    tr, wr, _ = _rates(t_robot, T_robot)
    tc, wc, _ = _rates(t_cam, T_cam)
    if np.std(wr) < 1e-9 or np.std(wc) < 1e-9:
        raise DegenerateError("the streams do not rotate: no angular rate to align the clocks on")

    def corr(off: float) -> float:
        inside = (tc + off >= tr[0]) & (tc + off <= tr[-1])
        if inside.sum() < max(10, 0.3 * len(tc)):
            return -1.0
        a = np.interp(tc[inside] + off, tr, wr)
        b = wc[inside]
        a, b = a - a.mean(), b - b.mean()
        den = float(np.sqrt((a @ a) * (b @ b)))
        return float(a @ b) / den if den > 0 else -1.0

    step = max(float(np.median(np.diff(tc))) / 4, 1e-3)
    grid = np.arange(-search_s, search_s + step / 2, step)
    vals = np.array([corr(o) for o in grid])
    k = int(np.argmax(vals))
    fine = np.linspace(grid[k] - step, grid[k] + step, 41)
    fv = np.array([corr(o) for o in fine])
    j = int(np.argmax(fv))
    off = float(fine[j])
    if 0 < j < len(fine) - 1:
        a, b, c = fv[j - 1], fv[j], fv[j + 1]
        den = a - 2 * b + c
        if den < 0:
            off += float(np.clip(0.5 * (a - c) / den, -1, 1)) * (fine[1] - fine[0])
    return off, float(fv[j])


def _check_overlap(tr: np.ndarray, tc: np.ndarray, off: float, *, known: bool) -> None:
    """The board stream, shifted by ``off``, overlaps the robot stream in time (a known
    offset must be finite; an estimated one is searched within ±1 s of none)."""
    if not np.isfinite(off):
        raise InputError(f"--offset-s {off}: the clock offset must be a finite number of seconds")
    gap = min(tr[-1], tc[-1] + off) - max(tr[0], tc[0] + off)  # the overlap (s), < 0 apart
    if (known and gap <= 0) or (not known and gap <= -1.0):
        shift = f" + offset {off:g} s" if known else ""
        raise InputError(
            f"the streams do not overlap in time: robot t = [{tr[0]:.6g}, {tr[-1]:.6g}] s, board "
            f"t{shift} = [{tc[0] + off:.6g}, {tc[-1] + off:.6g}] s"
            + ("" if known else "; give --offset-s when the clocks differ by more than 1 s")
        )


def _mean_pose(T: np.ndarray) -> np.ndarray:
    from calibkit.geometry import average_transforms

    return average_transforms(T)


def stations_from_streams(
    t_robot: np.ndarray,
    T_robot: np.ndarray,
    t_cam: np.ndarray,
    T_cam: np.ndarray,
    *,
    offset_s: float | None = None,
    mode: str = "still",
    still_rad_s: float = 0.02,
    still_m_s: float = 0.005,
    min_still_s: float = 0.3,
) -> StreamStations:
    """Stations (``calibkit.handeye.Station``, ids ``seg00…`` / ``t…``) from the two streams
    (module docstring). ``offset_s``: known offset, or None to estimate it."""
    from scipy.spatial.transform import Rotation, Slerp

    from calibkit.handeye import Station

    tr, Tr = np.asarray(t_robot, float), np.asarray(T_robot, float)
    tc, Tc = np.asarray(t_cam, float), np.asarray(T_cam, float)
    if mode not in ("still", "all"):
        raise InputError(f"unknown stream mode {mode!r}; use still or all")
    _check_overlap(tr, tc, 0.0 if offset_s is None else float(offset_s), known=offset_s is not None)
    estimated = offset_s is None
    off, corr = (
        estimate_stream_offset(tr, Tr, tc, Tc)
        if offset_s is None
        else (float(offset_s), float("nan"))
    )
    slerp = Slerp(tr, Rotation.from_matrix(Tr[:, :3, :3]))

    def robot_at(times: np.ndarray) -> np.ndarray:
        T = np.tile(np.eye(4), (len(times), 1, 1))
        T[:, :3, :3] = slerp(times).as_matrix()
        for a in range(3):
            T[:, a, 3] = np.interp(times, tr, Tr[:, a, 3])
        return T

    inside = (tc + off >= tr[0]) & (tc + off <= tr[-1])
    stations: list[Station] = []
    spans: list[tuple[float, float]] = []
    if mode == "still":
        tm, w, v = _rates(tr, Tr)
        still = (w < still_rad_s) & (v < still_m_s)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            t0, t1 = tm[a], tm[b - 1]
            if t1 - t0 < min_still_s:
                continue
            sel = inside & (tc + off >= t0) & (tc + off <= t1)
            if sel.sum() < 2:
                continue
            Tb = _mean_pose(Tc[sel])
            Tbe = _mean_pose(robot_at(tc[sel] + off))
            stations.append(Station(f"seg{len(stations):02d}", Tbe, Tb))
            spans.append((float(t0 - off), float(t1 - off)))
    else:
        Tbe = robot_at(tc[inside] + off)
        for k, i in enumerate(np.flatnonzero(inside)):
            stations.append(Station(f"t{tc[i]:.3f}", Tbe[k], Tc[i]))
            spans.append((float(tc[i]), float(tc[i])))
    if len(stations) < 3:
        raise DegenerateError(
            f"only {len(stations)} station(s) from the streams ({mode}): "
            + (
                "the robot never stays still long enough; pause at each pose or use mode all"
                if mode == "still"
                else "the streams barely overlap"
            )
        )
    return StreamStations(tuple(stations), off, estimated, corr, tuple(spans), mode)
