"""What a fused stream learns about itself: which detections belong to which physical
target (association), how noisy each detection is (a noise model fitted to the stream's own
residuals) and the camera's lever arm about its vibration pivot.

All three are estimated from the whole recorded stream, alternately (:func:`analyse`):

1. **Seed tracks** on the quietest frames (lowest IMU angular rate, where detections are
   least blurred): per frame, points join existing tracks by a minimum-cost assignment
   within ``gate_m``; fragments that never share a frame and lie within ``gate_m`` are
   merged, tracks with fewer than ``min_track`` points dissolved.
2. **Re-associate every point** to the seeded tracks, frame by frame (Hungarian assignment,
   one point per track per frame), on the distance to the track's centre at that time (a
   centred, robust, inverse-variance running mean over ``centre_window_s``), normalised by
   the point's noise: a Mahalanobis gate. A point further than the χ²₃ 99.9 % bound from
   every free track is an **outlier**: flagged, kept out of every estimate.
3. **Noise model** — per-axis 1σ of a detection, linear in what makes it noisy::

       σᵢ = c₀ + c_z·zᵢ² + c_ω·‖ωᵢ‖ + c_a·‖aᵢ‖     (z: depth in the camera, m;
                                                    ω, a: IMU rate and gravity-free
                                                    acceleration at the frame)

   fitted by non-negative least squares to the residuals about the track centres
   (E‖r‖ = 1.596 σ for a 3D Gaussian), iteratively reweighted, outliers excluded.
4. **Lever arm**: the camera turns about a pivot ``ρ`` (camera frame) behind it, so its
   origin moves by ``R_nom (I − ΔR) ρ`` when the IMU sees the rotation ``ΔR``; the
   attitude compensation does not see it. ``ρ`` is the weighted least-squares fit of the
   residuals, applied only when it is significant (χ²₃ 99.9 %) and shorter than 0.5 m.

Steps 2–4 repeat (twice) with the refined noise; the result says what was found.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NOISE_TERMS", "StreamModel", "analyse", "fit_noise", "track_centres"]

#: The terms of the noise model, in the order of its coefficients.
NOISE_TERMS = ("c0_m", "cz_m_per_m2", "comega_m_per_rad_s", "cacc_m_per_m_s2")
#: χ²₃ 99.9 % (normalised squared distance of a 3D Gaussian point) and E‖r‖/σ in 3D.
CHI2_3_999 = 16.27
MEAN_NORM_3D = 1.5958
SIGMA_FLOOR_M = 2e-4


@dataclass(frozen=True)
class StreamModel:
    """What :func:`analyse` learned: per-row ``track`` (−1: not associated), ``outlier``
    (bool), estimated 1σ per axis ``sigma_m``, the noise-model coefficients (``noise``,
    in :data:`NOISE_TERMS` order), the lever arm ``pivot_m`` (camera frame; zeros when not
    significant) with its 1σ, whether it was applied, and per-row ``correction`` (m, added to
    the compensated points)."""

    track: np.ndarray
    outlier: np.ndarray
    sigma_m: np.ndarray
    noise: np.ndarray
    pivot_m: np.ndarray
    pivot_sigma_m: np.ndarray
    pivot_applied: bool
    correction: np.ndarray
    n_seed_tracks: int


def _frames(frame: np.ndarray, t: np.ndarray) -> list[np.ndarray]:
    """Row indices per frame, in time order."""
    order = np.lexsort((np.arange(len(t)), t))
    f = frame[order]
    cut = np.flatnonzero(f[1:] != f[:-1]) + 1
    return np.split(order, cut)


def _assign(cost: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost one-to-one assignment of rows (points) to columns (tracks); pairs whose
    cost exceeds ``bound`` are not made. Returns (row, column) index arrays."""
    from scipy.optimize import linear_sum_assignment

    big = np.where(np.isfinite(cost), cost, 1e18)
    r, c = linear_sum_assignment(np.minimum(big, 1e18))
    keep = big[r, c] <= bound
    return r[keep], c[keep]


def _seed(
    t: np.ndarray, frame: np.ndarray, p: np.ndarray, use: np.ndarray, gate: float, min_track: int
) -> np.ndarray:
    """Greedy online association of the rows in ``use`` (see the module docstring, step 1)."""
    ids = np.full(len(p), -1)
    centre: list[np.ndarray] = []
    hist: list[list[np.ndarray]] = []
    for rows in _frames(frame, t):
        rows = rows[use[rows]]
        if not len(rows):
            continue
        if centre:
            C = np.array(centre)
            cost = np.linalg.norm(p[rows, None, :] - C[None], axis=2)
            r, c = _assign(cost, gate)
        else:
            r = c = np.zeros(0, int)
        for i, k in zip(r, c, strict=True):
            ids[rows[i]] = k
            hist[k].append(p[rows[i]])
            if len(hist[k]) <= 25 or len(hist[k]) % 5 == 0:  # the median of the last 25, refreshed
                centre[k] = np.median(np.array(hist[k][-25:]), axis=0)
        free = np.ones(len(rows), bool)
        free[r] = False
        for i in np.flatnonzero(free):
            ids[rows[i]] = len(centre)
            centre.append(p[rows[i]].copy())
            hist.append([p[rows[i]]])
    return _tidy(ids, frame, p, gate, min_track)


def _tidy(
    ids: np.ndarray, frame: np.ndarray, p: np.ndarray, gate: float, min_track: int
) -> np.ndarray:
    """Merge fragments of one target (within ``gate`` of each other, sharing < 5 % of their
    frames), dissolve tracks shorter than ``min_track``, renumber by first appearance."""
    ids = ids.copy()
    while True:
        labels = [k for k in np.unique(ids[ids >= 0])]
        if len(labels) < 2:
            break
        med = {k: np.median(p[ids == k], axis=0) for k in labels}
        fr = {k: set(frame[ids == k]) for k in labels}
        best = None
        for a_i, a in enumerate(labels):
            for b in labels[a_i + 1 :]:
                d = float(np.linalg.norm(med[a] - med[b]))
                if d >= gate:
                    continue
                share = len(fr[a] & fr[b]) / max(1, min(len(fr[a]), len(fr[b])))
                if share < 0.05 and (best is None or d < best[0]):
                    best = (d, a, b)
        if best is None:
            break
        ids[ids == best[2]] = best[1]
    counts = np.bincount(ids[ids >= 0]) if (ids >= 0).any() else np.zeros(0, int)
    ids[(ids >= 0) & (counts[np.maximum(ids, 0)] < min_track)] = -1
    out = np.full_like(ids, -1)
    seen: dict[int, int] = {}
    for i, k in enumerate(ids):
        if k >= 0:
            out[i] = seen.setdefault(int(k), len(seen))
    return out


def track_centres(
    t: np.ndarray, p: np.ndarray, w: np.ndarray, span_s: float, *, iterations: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Centred running mean of one track's points (n, 3) at their times, over ±span_s/2,
    inverse-variance weighted (``w``) and Tukey-reweighted about the previous iterate (a
    point further than 4.685·σ of its own noise scale counts 0). Returns the centres and
    the final per-point weights (0 for rejected points)."""
    n = len(t)
    lo = np.searchsorted(t, t - span_s / 2, side="left")
    hi = np.searchsorted(t, t + span_s / 2, side="right")
    sig = 1.0 / np.sqrt(np.maximum(w, 1e-300))
    ww = w.copy()
    c = np.full((n, 3), np.nan)
    for it in range(iterations + 1):
        cw = np.concatenate([[0.0], np.cumsum(ww)])
        cp = np.concatenate([np.zeros((1, 3)), np.cumsum(ww[:, None] * p, axis=0)])
        s = cw[hi] - cw[lo]
        with np.errstate(invalid="ignore", divide="ignore"):
            c = (cp[hi] - cp[lo]) / s[:, None]
        if it == iterations:
            break
        if it == 0:  # start from a running median-like anchor: the plain mean is pulled by outliers
            c = _running_median(t, p, span_s)
        u = np.linalg.norm(p - c, axis=1) / (4.685 * sig)
        ww = w * np.where(u < 1, (1 - u * u) ** 2, 0.0)
    return c, ww


def _running_median(t: np.ndarray, p: np.ndarray, span_s: float) -> np.ndarray:
    """Coordinate-wise median over ±span_s/2, evaluated on a coarse grid (every
    span_s/4) and interpolated: robust anchor for the first reweighting."""
    grid = np.arange(t[0], t[-1] + span_s / 4, span_s / 4)
    lo = np.searchsorted(t, grid - span_s / 2, side="left")
    hi = np.searchsorted(t, grid + span_s / 2, side="right")
    m = np.array(
        [np.median(p[a:b], axis=0) if b > a else [np.nan] * 3 for a, b in zip(lo, hi, strict=True)]
    )
    ok = np.isfinite(m).all(axis=1)
    return np.column_stack([np.interp(t, grid[ok], m[ok, k]) for k in range(3)])


def _features(z_cam: np.ndarray, omega: np.ndarray | None, acc: np.ndarray | None) -> np.ndarray:
    n = len(z_cam)
    om = np.nan_to_num(omega, nan=0.0) if omega is not None else np.zeros(n)
    ac = np.nan_to_num(acc, nan=0.0) if acc is not None else np.zeros(n)
    return np.column_stack([np.ones(n), np.nan_to_num(z_cam, nan=0.0) ** 2, om, ac])


def fit_noise(
    F: np.ndarray, r_norm: np.ndarray, use: np.ndarray, *, iterations: int = 4
) -> np.ndarray:
    """Noise-model coefficients (≥ 0) from the residual norms ``r_norm`` of the rows in
    ``use``: non-negative least squares of ``‖r‖ / 1.596`` on the features ``F``, each row
    weighted by its predicted σ (relative error), rows beyond the χ²₃ 99.9 % bound of the
    current model dropped, repeated ``iterations`` times. Columns that do not vary (no IMU)
    are fitted as 0."""
    from scipy.optimize import nnls

    y = r_norm / MEAN_NORM_3D
    active = np.ptp(F[use], axis=0) > 1e-12 if use.any() else np.zeros(F.shape[1], bool)
    active[0] = True
    coef = np.zeros(F.shape[1])
    coef[0] = float(np.median(y[use])) if use.any() else SIGMA_FLOOR_M
    keep = use.copy()
    for _ in range(iterations):
        sig = np.maximum(F @ coef, SIGMA_FLOOR_M)
        keep = use & (r_norm <= np.sqrt(CHI2_3_999) * sig)
        if keep.sum() < 10:
            break
        A = F[keep][:, active] / sig[keep, None]
        c, _ = nnls(A, y[keep] / sig[keep])
        coef = np.zeros(F.shape[1])
        coef[active] = c
    if not np.any(coef > 0):
        coef[0] = SIGMA_FLOOR_M
    return coef


def _pivot(r: np.ndarray, A: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Lever arm ρ from residuals r ≈ −A ρ (weighted least squares); significant when its
    χ²₃ exceeds the 99.9 % bound and ‖ρ‖ < 0.5 m."""
    ok = np.isfinite(r).all(axis=1) & np.isfinite(A).all(axis=(1, 2)) & (w > 0)
    if ok.sum() < 30:
        return np.zeros(3), np.full(3, np.inf), False
    N = np.einsum("n,nji,njk->ik", w[ok], A[ok], A[ok])
    b = -np.einsum("n,nji,nj->i", w[ok], A[ok], r[ok])
    try:
        cov = np.linalg.inv(N)
    except np.linalg.LinAlgError:
        return np.zeros(3), np.full(3, np.inf), False
    rho = cov @ b
    chi2 = float(rho @ N @ rho)
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return rho, sig, bool(chi2 > CHI2_3_999 and np.linalg.norm(rho) < 0.5)


def analyse(
    t: np.ndarray,
    frame: np.ndarray,
    p: np.ndarray,
    z_cam: np.ndarray,
    *,
    omega: np.ndarray | None = None,
    acc: np.ndarray | None = None,
    lever: np.ndarray | None = None,
    gate_m: float = 0.15,
    min_track: int = 5,
    centre_window_s: float = 2.0,
    track: np.ndarray | None = None,
) -> StreamModel:
    """Association, noise model and lever arm of a stream of base-frame points ``p`` (n, 3)
    (NaN rows: no point), see the module docstring. ``lever`` (n, 3, 3): ``R_nom − R_comp``
    per row (the lever-arm design matrix), None to skip the lever arm. ``track``: a given
    association (kept; only outliers are flagged within it)."""
    n = len(p)
    valid = np.isfinite(p).all(axis=1)
    F = _features(z_cam, omega, acc)
    if track is not None:
        ids = np.where(valid, np.asarray(track), -1)
        n_seed = len(np.unique(ids[ids >= 0]))
    else:
        use = valid.copy()
        if omega is not None and np.isfinite(omega[valid]).any():
            om = np.where(np.isfinite(omega), omega, np.inf)
            use &= om <= np.nanpercentile(omega[valid], 40)
        ids = _seed(t, frame, p, use, gate_m, min_track)
        n_seed = len(np.unique(ids[ids >= 0]))
    coef = None
    corr = np.zeros((n, 3))
    rho, rho_sig, applied = np.zeros(3), np.full(3, np.inf), False
    outlier = np.zeros(n, bool)
    q = p.copy()
    for _pass in range(3):
        sig = np.maximum(F @ coef, SIGMA_FLOOR_M) if coef is not None else None
        centres = _centres_all(t, q, ids, sig, centre_window_s)
        if track is None and (ids >= 0).any():
            ids, outlier = _reassociate(t, frame, q, centres, ids, sig, gate_m)
            centres = _centres_all(t, q, ids, sig, centre_window_s)
        else:
            outlier = np.zeros(n, bool)
        res = np.full((n, 3), np.nan)
        cur = ids >= 0
        res[cur] = q[cur] - centres[cur]
        rn = np.linalg.norm(res, axis=1)
        fit = cur & np.isfinite(rn) & ~outlier
        coef = fit_noise(F, np.nan_to_num(rn, nan=np.inf), fit)
        sig = np.maximum(F @ coef, SIGMA_FLOOR_M)
        if track is not None:
            outlier = cur & (rn > np.sqrt(CHI2_3_999) * sig)
        if lever is not None and _pass < 2:
            # residuals of the uncorrected points about centres of the (corrected) points
            r0 = p - centres
            rho, rho_sig, applied = _pivot(r0, lever, np.where(fit, 1 / sig**2, 0.0))
            corr = np.einsum("nij,j->ni", lever, rho) if applied else np.zeros((n, 3))
            corr = np.nan_to_num(corr)
            q = p + corr
    assert coef is not None
    sig = np.maximum(F @ coef, SIGMA_FLOOR_M)
    return StreamModel(ids, outlier & (ids >= 0), sig, coef, rho if applied else np.zeros(3),
                       rho_sig, applied, corr, n_seed)  # fmt: skip


def _centres_all(
    t: np.ndarray, p: np.ndarray, ids: np.ndarray, sig: np.ndarray | None, span_s: float
) -> np.ndarray:
    """Every track's centre at each of its rows' times (n, 3; NaN for rows without a track)."""
    c = np.full_like(p, np.nan)
    for k in np.unique(ids[ids >= 0]):
        rows = np.flatnonzero(ids == k)
        rows = rows[np.argsort(t[rows], kind="stable")]
        wk = 1 / sig[rows] ** 2 if sig is not None else np.full(len(rows), 1.0 / 0.01**2)
        c[rows], _ = track_centres(t[rows], p[rows], wk, span_s)
    return c


def _reassociate(
    t: np.ndarray,
    frame: np.ndarray,
    p: np.ndarray,
    centres: np.ndarray,
    ids: np.ndarray,
    sig: np.ndarray | None,
    gate_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2 of the module docstring: every valid point to the track whose centre at that
    time is nearest in units of the point's σ, one point per track per frame; points beyond
    the gate of every free track are outliers (kept on their nearest track, flagged)."""
    labels = np.unique(ids[ids >= 0])
    groups = _frames(frame, t)
    tf = np.array([t[g[0]] for g in groups])
    # each track's centre as a function of time: its rows' centres, interpolated to every frame
    C = np.full((len(groups), len(labels), 3), np.nan)
    for j, k in enumerate(labels):
        rows = np.flatnonzero((ids == k) & np.isfinite(centres).all(axis=1))
        rows = rows[np.argsort(t[rows], kind="stable")]
        if len(rows):
            for a in range(3):
                C[:, j, a] = np.interp(tf, t[rows], centres[rows, a])
    valid = np.isfinite(p).all(axis=1)
    new = np.full(len(p), -1)
    outlier = np.zeros(len(p), bool)
    gi = np.zeros(len(p), int)  # the frame group of every row
    for g, rows in enumerate(groups):
        gi[rows] = g
    rows_v = np.flatnonzero(valid)
    d_all = np.linalg.norm(p[rows_v, None, :] - C[gi[rows_v]], axis=2)  # (m, K)
    s_all = sig[rows_v] if sig is not None else np.full(len(rows_v), gate_m / 4)
    cost_all = (d_all / s_all[:, None]) ** 2
    best = np.argmin(np.where(np.isfinite(cost_all), cost_all, np.inf), axis=1)
    # frames where two points want the same track need an assignment; the rest take their best
    key = gi[rows_v] * (len(labels) + 1) + best
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    clash = cnt[inv] > 1
    ok = ~clash
    m = np.arange(len(rows_v))
    new[rows_v[ok]] = labels[best[ok]]
    c_best = cost_all[m, best]
    d_best = d_all[m, best]
    outlier[rows_v[ok]] = (c_best[ok] > CHI2_3_999) if sig is not None else (d_best[ok] > gate_m)
    for g in np.unique(gi[rows_v[clash]]):
        rows = groups[g]
        rows = rows[valid[rows]]
        idx = np.searchsorted(rows_v, rows)
        cost, d = cost_all[idx], d_all[idx]
        r, c = _assign(cost, np.inf)
        new[rows[r]] = labels[c]
        outlier[rows[r]] = cost[r, c] > CHI2_3_999 if sig is not None else d[r, c] > gate_m
        for i in np.setdiff1d(np.arange(len(rows)), r):  # more points than tracks this frame
            new[rows[i]] = labels[int(np.nanargmin(d[i]))]
            outlier[rows[i]] = True
    return new, outlier
