"""The machine a run ran on, as its provenance records it."""

import os

from lavqa_sumo.core.machine import SIMD_FLAGS, cpu_name, machine


def test_machine_names_the_cpu_its_count_and_its_vector_instructions():
    m = machine()
    assert m["cpu"] == cpu_name() and m["cpu"]
    assert m["cpus"] == os.cpu_count()
    assert set(m["simd"]) <= set(SIMD_FLAGS) and m["simd"] == [f for f in SIMD_FLAGS if f in m["simd"]]
    if os.path.exists("/proc/cpuinfo"):
        flags = next(line for line in open("/proc/cpuinfo") if line.startswith("flags")).split(":", 1)[1].split()
        assert m["simd"] == [f for f in SIMD_FLAGS if f in flags]
