"""What machine a run ran on, for its provenance (``config.json``, the benchmarks' headers).

The compiled kernels (numba) are built for the host CPU, so the last bits of a float can differ between
machines whose CPUs differ in their vector instructions; the outcomes of a trial do not (docs/performance.md).
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

__all__ = ["cpu_name", "machine"]

SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f")
"""The CPU's vector instruction sets that change how the compiled kernels are built."""


def _cpuinfo() -> list[str]:
    try:
        return Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return []


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo``; the platform's processor elsewhere)."""
    for line in _cpuinfo():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def machine() -> dict:
    """``{"cpu", "cpus", "simd"}``: the model name, the number of CPUs and which of :data:`SIMD_FLAGS` the
    CPU has (empty where ``/proc/cpuinfo`` is not there)."""
    flags: set[str] = set()
    for line in _cpuinfo():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            break
    return {"cpu": cpu_name(), "cpus": os.cpu_count(), "simd": [f for f in SIMD_FLAGS if f in flags]}
