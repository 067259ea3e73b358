"""Optional compiled kernels: numba when it is importable, the numpy reference otherwise.

A hot numerical kernel (the tracker's step, the batched collision probability, the LICOM) has a numpy
reference implementation, which is the definition a test checks against, and may have a loop-style
twin compiled by numba. :data:`JIT` says whether the twin is used: numba installed (it is a dependency,
from PyPI) and the environment variable ``LAVQA_SUMO_JIT`` not ``0``. Without numba (an exotic platform,
or ``LAVQA_SUMO_JIT=0``) every kernel falls back to its numpy reference, with the same results up to
floating-point rounding and slower. Compiled code is cached on disk (numba's ``cache=True``), so a new
worker process loads it instead of compiling again.
"""

from __future__ import annotations

import os

__all__ = ["JIT", "njit"]


def _numba():
    if os.environ.get("LAVQA_SUMO_JIT", "1").strip() == "0":
        return None
    try:
        import numba
    except Exception:  # not installed, or broken on this platform: the numpy references are used
        return None
    return numba


_NUMBA = _numba()
JIT: bool = _NUMBA is not None


def njit(fn):
    """``numba.njit(cache=True)`` of ``fn`` when :data:`JIT`, else ``fn`` unchanged (callers pick the numpy
    reference when not :data:`JIT`, so an uncompiled loop kernel is only ever run by a test)."""
    if _NUMBA is None:
        return fn
    return _NUMBA.njit(cache=True, nogil=True)(fn)


def njit_inline(fn):
    """:func:`njit`, inlined into the compiled functions that call it (numba's ``inline="always"``): for a
    small helper of a kernel's inner loop, whose call and tuple of results would cost more than its work."""
    if _NUMBA is None:
        return fn
    return _NUMBA.njit(cache=True, nogil=True, inline="always")(fn)
