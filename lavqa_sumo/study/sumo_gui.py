"""A trial's LICOM at one moment as a sumo-gui scene (``python -m lavqa_sumo.sumo_gui``): the trial rerun
with the EKF (deterministic in its seed), its map at the moment, written by
:func:`lavqa_sumo.sim.gui_export.write_sumo_gui`."""

from __future__ import annotations

from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.sim.boundary import Simulator
from lavqa_sumo.sim.gui_export import write_sumo_gui

__all__ = ["trial_gui_export"]


def trial_gui_export(
    simulator: Simulator,
    scenario,
    trial: int,
    seed: int,
    method: str,
    latency_s: float,
    time_s: float,
    out: Path,
    note: str,
) -> tuple[Path, Path]:
    """Trial ``trial`` of ``method`` (base seed ``seed``; an operator method at ``latency_s``), its LICOM
    at ``latency_s`` at ``time_s`` into ``out`` (the additional file and the ``.sumocfg``, whose
    comment is ``note``). A moment outside the trial is an ``InputError`` naming ``--time-s``."""
    from lavqa_sumo.study.analysis import footprints_at, map_at, tracked_trial
    from lavqa_sumo.study.trial import trial_seed

    st = tracked_trial(simulator, scenario, trial, trial_seed(seed, scenario.name, trial), method, latency_s * 1000.0)
    step_s = st.step_s
    k = int(round(time_s / step_s))
    if not 0 <= k < len(st.result.ego_pose):
        raise InputError(f"--time-s: the trial lasts {(len(st.result.ego_pose) - 1) * step_s:.2f} s, got {time_s:g}")
    m = map_at(st, k, latency_s)
    name = f"{scenario.name}_{method}_t{k * step_s:.2f}s_tau{latency_s:g}s"
    return write_sumo_gui(m, scenario.network, out, name, note, footprints_at(st, k))
