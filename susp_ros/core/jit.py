"""The compiled kernels' one build rule: a serial and a threaded variant of one numba function."""
from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

__all__ = ["njit_variant"]


def njit_variant(fn: Callable[..., Any], name: str, parallel: bool) -> Callable[..., Any]:
    """``fn`` compiled with numba (``cache=True, nogil=True``), threaded over designs or not.

    A distinct function object (its own qualname ``name``, so its own cache file) is built for each
    variant: numba caches one compilation per function, so the serial and parallel builds of one
    source function would otherwise overwrite each other's cache.
    """
    import numba

    variant = types.FunctionType(fn.__code__, fn.__globals__, name)
    variant.__qualname__ = name
    return numba.njit(cache=True, nogil=True, parallel=parallel)(variant)
