"""Run the small dense linear algebra of the solvers on one BLAS thread.

The solvers factor many small matrices (a few hundred unknowns). Multi-threaded
OpenBLAS makes each of those *slower* — on a loaded 2-core machine a 102x102 solve
took 63 ms instead of 0.07 ms — so solver entry points limit BLAS to one thread while
they run (threadpoolctl; the caller's setting is restored afterwards).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def single_threaded_blas(fn: F) -> F:
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
