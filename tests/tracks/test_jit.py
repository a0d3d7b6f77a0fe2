"""tracks/infra/jit.py: kernels keep numba's on-disk cache, and still compile where it has no
folder."""

from __future__ import annotations

import numba.core.caching
import pytest

from symnav.tracks.infra.jit import kernel


def _double(x):
    return 2 * x


def _halve(x):
    return x / 2


def test_a_kernel_keeps_the_on_disk_cache_and_its_options() -> None:
    compiled = kernel(_double, error_model="numpy")
    assert isinstance(compiled._cache, numba.core.caching.FunctionCache)
    assert compiled.targetoptions["error_model"] == "numpy"
    assert compiled(21) == 42
    decorated = kernel(nogil=True)(_halve)
    assert decorated.targetoptions["nogil"] and decorated(3.0) == 1.5


def test_without_a_folder_for_the_cache_a_kernel_compiles_without_it(monkeypatch) -> None:
    """A read-only install and no writable home: numba's njit(cache=True) refuses."""
    monkeypatch.setattr(numba.core.caching.CacheImpl, "_locator_classes", [])
    with pytest.raises(RuntimeError, match="no locator available"):
        numba.njit(cache=True)(_double)
    compiled = kernel(_double)
    assert isinstance(compiled._cache, numba.core.caching.NullCache)
    assert compiled(4) == 8
