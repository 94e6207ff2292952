"""Order statistics without ``np.median`` / ``np.percentile``.

Both import ``numpy.ma`` on first use (8–15 ms of a CLI start-up, paid inside the first
detection thread while the others wait on the import lock) and sort more than needed.
These give the same values (linear interpolation, numpy's default) by partitioning.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def percentile(a: npt.ArrayLike, q: float) -> float:
    """``np.percentile(a, q)`` of the flattened ``a`` (NaN when empty)."""
    x = np.asarray(a, dtype=float).reshape(-1)
    if x.size == 0:
        return float("nan")
    pos = (x.size - 1) * q / 100.0
    i = int(np.floor(pos))
    j = min(i + 1, x.size - 1)
    p = np.partition(x, [i, j]) if j != i else np.partition(x, i)
    return float(p[i] + (pos - i) * (p[j] - p[i]))


def median(a: npt.ArrayLike) -> float:
    """``np.median(a)`` of the flattened ``a`` (NaN when empty)."""
    return percentile(a, 50.0)


def median_axis1(a: np.ndarray) -> np.ndarray:
    """``np.median(a, axis=1)`` for a short axis 1 (no NaN): sorting it directly is 3x
    faster than numpy's general median there."""
    s = np.sort(a, axis=1)
    m = s.shape[1]
    return s[:, m // 2] if m % 2 else 0.5 * (s[:, m // 2 - 1] + s[:, m // 2])
