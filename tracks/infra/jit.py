"""How symnav compiles a kernel: numba's `njit` with its on-disk cache, never fastmath.

numba caches a compiled kernel beside its source file, or in the user's cache folder, or in
NUMBA_CACHE_DIR. Where it finds none it may write (a read-only install and no writable home),
`njit(cache=True)` refuses; `kernel` then compiles without the cache, so every process pays
the compile (a few seconds) instead of failing. numba is imported only when a kernel is made.

This module sits in `tracks/`, the lowest layer, because every layer has kernels.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def kernel(fn: Callable | None = None, /, **options: Any) -> Any:
    """`njit(cache=True, **options)(fn)`, or the same without the cache where numba has no
    folder for it. Also a decorator: `@kernel` or `@kernel(nogil=True)`."""
    if fn is None:
        return lambda f: kernel(f, **options)
    from numba import njit

    try:
        return njit(cache=True, **options)(fn)
    except RuntimeError as exc:
        if "no locator available" not in str(exc):
            raise
        return njit(cache=False, **options)(fn)
