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

__all__ = [
    "StreamStations",
    "StreamUncertainty",
    "estimate_stream_offset",
    "offset_sigma",
    "stations_from_streams",
    "stream_uncertainty",
]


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
    #: the σ that survive correlated errors, once computed (:func:`stream_uncertainty`)
    uncertainty: StreamUncertainty | None = None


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


# --------------------------------------------------------------------------- uncertainty


@dataclass(frozen=True)
class StreamUncertainty:
    """What a stream's errors correlated in time (SLAM or tracker drift) and its clock do
    to the hand-eye 1σ (:func:`stream_uncertainty`).

    The board-pose error is modelled as white noise plus a random walk in time, both
    fitted to the stations' residuals by their variogram (half the mean squared difference
    of two stations' residuals against the time between them: σ_w² + q² Δt / 2); the σ of
    the camera transform is the spread of the solutions on ``simulations`` streams drawn
    from that model around the solution (a parametric bootstrap: the per-station
    covariance and leave-one-out treat drift as independent errors and miss it). The
    clock offset's σ (s; a jackknife over time blocks of the board stream; None when the
    offset was given) is propagated by rebuilding the stations at offset + σ."""

    offset_sigma_s: float | None
    walk_translation_mm_per_sqrt_s: float
    walk_rotation_deg_per_sqrt_s: float
    white_translation_mm: float
    white_rotation_deg: float
    simulations: int
    drift_translation_mm: tuple[float, float, float]
    drift_rotation_deg: tuple[float, float, float]
    offset_translation_mm: tuple[float, float, float]
    offset_rotation_deg: tuple[float, float, float]

    def to_dict(self) -> dict[str, object]:
        return {
            "clock_offset_sigma_s": self.offset_sigma_s,
            "error_model": {
                "random_walk_translation_mm_per_sqrt_s": self.walk_translation_mm_per_sqrt_s,
                "random_walk_rotation_deg_per_sqrt_s": self.walk_rotation_deg_per_sqrt_s,
                "white_translation_mm": self.white_translation_mm,
                "white_rotation_deg": self.white_rotation_deg,
            },
            "simulations": self.simulations,
            "drift_1sigma_translation_mm": list(self.drift_translation_mm),
            "drift_1sigma_rotation_deg": list(self.drift_rotation_deg),
            "clock_offset_effect_translation_mm": list(self.offset_translation_mm),
            "clock_offset_effect_rotation_deg": list(self.offset_rotation_deg),
        }


def offset_sigma(
    t_robot: np.ndarray,
    T_robot: np.ndarray,
    t_cam: np.ndarray,
    T_cam: np.ndarray,
    *,
    blocks: int = 8,
) -> float:
    """σ (s) of :func:`estimate_stream_offset`: a jackknife over ``blocks`` contiguous time
    blocks of the board stream (robust to errors correlated in time)."""
    edges = np.linspace(t_cam[0], t_cam[-1], blocks + 1)
    offs = []
    for k in range(blocks):
        keep = (t_cam < edges[k]) | (t_cam > edges[k + 1])
        if keep.sum() < 20:
            continue
        try:
            offs.append(estimate_stream_offset(t_robot, T_robot, t_cam[keep], T_cam[keep])[0])
        except DegenerateError:
            continue
    if len(offs) < 3:
        return float("nan")
    from calibkit.handeye import _jackknife_sigma

    return float(_jackknife_sigma(np.array(offs)[:, None])[0])


def _variogram(r: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    """White variance σ_w² and random-walk rate q² (per component, per second) of a
    residual series ``r`` (n, 3) at times ``t``: least squares, both >= 0, on the pairs'
    half mean squared differences, σ_w² + q² |Δt| / 2."""
    from scipy.optimize import nnls

    n = len(r)
    i, j = np.triu_indices(n, 1)
    if len(i) > 20000:
        pick = np.random.default_rng(0).choice(len(i), 20000, replace=False)
        i, j = i[pick], j[pick]
    y = 0.5 * ((r[i] - r[j]) ** 2).mean(axis=1)
    A = np.stack([np.ones_like(y), 0.5 * np.abs(t[i] - t[j])], axis=1)
    (w2, q2), _ = nnls(A, y)
    return float(w2), float(q2)


#: Stations the drift bootstrap solves at most (an even subsample in time beyond: the
#: random walk's part of the σ does not shrink with more stations, the white part does,
#: so the subsample's σ is if anything larger).
DRIFT_MAX_STATIONS = 240


def drift_sigma(
    setup: str,
    stations: list,
    times: np.ndarray,
    X: np.ndarray,
    *,
    method: str = "azb",
    simulations: int = 24,
    seed: int = 0,
    frame: str = "camera",
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The 1σ (translation mm, rotation deg) of the camera transform under a white +
    random-walk board-pose error fitted to the residuals (see :class:`StreamUncertainty`),
    and the fitted model (walk mm/√s, walk deg/√s, white mm, white deg). ``frame``: where
    the error lives — ``camera`` (a tracker's error, left of T_cam_target) or ``target``
    (a SLAM trajectory's drift in its world, right of it)."""
    from calibkit.geometry import (
        invert_transform,
        make_transform,
        matrix_from_rotvec,
        rotvec_from_matrix,
    )
    from calibkit.handeye import _MN, Station, _pose_deltas, _solve, _Z_from_X

    if len(stations) > DRIFT_MAX_STATIONS:
        pick = np.linspace(0, len(stations) - 1, DRIFT_MAX_STATIONS).round().astype(int)
        stations = [stations[k] for k in pick]
        times = times[pick]
    M, N = _MN(setup, stations)
    dt = np.diff(times, prepend=times[0])

    def errors(Xe: np.ndarray, Nn: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        """The variogram fits of the board-pose errors left by the solution ``Xe``."""
        Ze = _Z_from_X(M, Nn, Xe)
        Np = invert_transform(Xe) @ invert_transform(M) @ Ze
        Ee = Nn @ invert_transform(Np) if frame == "camera" else invert_transform(Np) @ Nn
        return _variogram(Ee[:, :3, 3], times), _variogram(rotvec_from_matrix(Ee[:, :3, :3]), times)

    Z = _Z_from_X(M, N, X)
    N_pred = invert_transform(X) @ invert_transform(M) @ Z
    (wt2, qt2), (wr2, qr2) = obs = errors(X, N)
    rng = np.random.default_rng(seed)

    def simulate(par: tuple[float, float, float, float], k: int) -> tuple[np.ndarray, np.ndarray]:
        """Solutions on ``k`` streams drawn from the model ``par`` (σ_w², q² per domain),
        their deviations from X, and the variogram fits of their residuals."""
        wt2, qt2, wr2, qr2 = par
        deltas, fits = [], []
        for _ in range(k):
            n = len(stations)
            walk_t = np.cumsum(rng.normal(0, 1, (n, 3)) * np.sqrt(qt2 * dt)[:, None], axis=0)
            walk_r = np.cumsum(rng.normal(0, 1, (n, 3)) * np.sqrt(qr2 * dt)[:, None], axis=0)
            et = walk_t + rng.normal(0, np.sqrt(wt2), (n, 3))
            er = walk_r + rng.normal(0, np.sqrt(wr2), (n, 3))
            D = make_transform(matrix_from_rotvec(er), et)
            Ns = D @ N_pred if frame == "camera" else N_pred @ D
            sim = [Station(s.id, s.T_base_ee, Ns[i]) for i, s in enumerate(stations)]
            Xs = _solve(setup, sim, method)[0]
            deltas.append(_pose_deltas(X, Xs)[0])
            (a, b), (c, d) = errors(Xs, Ns)
            fits.append((a, b, c, d))
        return np.array(deltas), np.array(fits)

    # The solution absorbs part of the error (a drift shared by the stations moves X and
    # Z, not the residuals), so the residuals' variogram underestimates the model: the
    # model is scaled until the simulated residuals show what the real ones show (one
    # correction, from the ratio of the fits; a component the residuals show nothing of
    # starts from a tenth of its sibling's size).
    par = np.array([wt2, max(qt2, 0.1 * wt2), wr2, max(qr2, 0.1 * wr2)])
    _, fits = simulate(tuple(par), max(8, simulations // 3))
    seen = np.array([obs[0][0], obs[0][1], obs[1][0], obs[1][1]])
    mean_fit = fits.mean(axis=0)
    ratio = np.where(mean_fit > 0, seen / np.maximum(mean_fit, 1e-300), 1.0)
    par = par * np.clip(ratio, 0.25, 100.0)
    d, _ = simulate(tuple(par), simulations)
    sig = np.sqrt((d**2).mean(axis=0))  # about the truth of the simulation: X itself
    wt2, qt2, wr2, qr2 = par
    model = (
        1000 * float(np.sqrt(qt2)),
        float(np.degrees(np.sqrt(qr2))),
        1000 * float(np.sqrt(wt2)),
        float(np.degrees(np.sqrt(wr2))),
    )
    return sig, model


def stream_uncertainty(
    setup: str,
    t_robot: np.ndarray,
    T_robot: np.ndarray,
    t_cam: np.ndarray,
    T_cam: np.ndarray,
    found: StreamStations,
    X: np.ndarray,
    *,
    method: str = "azb",
    simulations: int = 24,
) -> StreamUncertainty:
    """The σ of a stream hand-eye that survive errors correlated in time and the clock
    offset's uncertainty (:class:`StreamUncertainty`)."""
    from calibkit.handeye import _pose_deltas, _solve

    st = list(found.stations)
    times = np.array([0.5 * (a + b) for a, b in found.spans_s])  # one span per station
    # the error's frame is unknown (a tracker's camera frame, a SLAM world): both, the larger
    fits = [
        drift_sigma(setup, st, times, X, method=method, simulations=simulations, frame=f)
        for f in ("camera", "target")
    ]
    drift = np.maximum(fits[0][0], fits[1][0])
    model = fits[int(np.argmax([f[0][:3].sum() for f in fits]))][1]
    sig_off = None
    from_off = np.zeros(6)
    if found.estimated:
        sig_off = offset_sigma(t_robot, T_robot, t_cam, T_cam)
        if np.isfinite(sig_off) and sig_off > 0:
            try:
                moved = stations_from_streams(
                    t_robot,
                    T_robot,
                    t_cam,
                    T_cam,
                    offset_s=found.offset_s + sig_off,
                    mode=found.mode,
                )
                from_off = np.abs(
                    _pose_deltas(X, _solve(setup, list(moved.stations), method)[0])[0]
                )
            except (DegenerateError, InputError):
                pass

    def three(v: np.ndarray) -> tuple[float, float, float]:
        return float(v[0]), float(v[1]), float(v[2])

    return StreamUncertainty(
        sig_off,
        *model,
        simulations,
        three(drift[:3]),
        three(drift[3:]),
        three(from_off[:3]),
        three(from_off[3:]),
    )
