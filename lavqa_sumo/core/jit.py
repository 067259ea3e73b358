"""Optional compiled kernels: numba when it is importable, the numpy reference otherwise.

A hot numerical kernel (the tracker's step, the batched collision probability, the LICOM) has a numpy
reference implementation, which is the definition a test checks against, and may have a loop-style
twin compiled by numba. :data:`JIT` says whether the twin is used: numba installed (it is a dependency,
from PyPI) and the environment variable ``LAVQA_SUMO_JIT`` not ``0``. Without numba (an exotic platform,
or ``LAVQA_SUMO_JIT=0``) every kernel falls back to its numpy reference, with the same results up to
floating-point rounding and slower. One exception: the tracker's step
(:func:`lavqa_sumo.risk.tracking.ctrv_ekf_step`) runs its own loops as Python instead, with the compiled
kernel's bits, because the filter amplifies a last-bit difference (its numpy reference is what a test
holds it to). Compiled code is cached on disk (numba's ``cache=True``), so a new
worker process loads it instead of compiling again.
"""

from __future__ import annotations

import os

__all__ = ["COMPILES", "JIT", "njit"]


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
COMPILES: bool = JIT and not _NUMBA.config.DISABLE_JIT
"""Whether :func:`njit` really compiles: :data:`JIT`, and numba not told to run its kernels as Python
(``NUMBA_DISABLE_JIT=1``). A kernel whose arithmetic must not depend on it (the tracker's step, see
:func:`lavqa_sumo.risk.tracking.ctrv_ekf_step`) picks its library calls by this."""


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
