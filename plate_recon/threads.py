"""One BLAS thread for the small dense systems of a plate.

A plate's least squares, Cholesky and eigen-decompositions are a few hundred unknowns at most:
spread over threads they only wait for each other, and on a busy machine OpenBLAS's spinning
threads make a 200 x 200 Cholesky take 0.16 s instead of 1 ms (measured on the project's
2-core machine with another job running). :func:`single_blas_thread` holds BLAS to one thread
for the duration of a call (``threadpoolctl``; the batch's worker processes are started with
one thread already, ``batch.SINGLE_THREAD_ENV``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_controller: Any = None


def blas_threads_limited() -> AbstractContextManager:
    """A context in which BLAS runs on one thread (a no-op without ``threadpoolctl``)."""
    global _controller
    try:
        import threadpoolctl
    except ImportError:  # an optional speed-up, not a requirement of the results
        return nullcontext()
    if _controller is None:
        _controller = threadpoolctl.ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")


def single_blas_thread(func: F) -> F:
    """Decorator: run ``func`` under :func:`blas_threads_limited`."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with blas_threads_limited():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
