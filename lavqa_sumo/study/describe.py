"""What a scenario's ego does: its reference trajectory in SUMO at the middle of the start ranges, as the
rows of ``python -m lavqa_sumo.describe``'s table (:func:`describe_rows`)."""

from __future__ import annotations

from lavqa_sumo.scenario.load import load_scenario

__all__ = ["describe_rows"]


def describe_rows(names: list[str]) -> list[dict]:
    """One row per scenario (built-in name or ``.toml`` path): its routes, the reference's phases and
    speeds, its conflict zone and contact point, and the obstacle's start ranges (column -> text)."""
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.arrival import contact_point
    from lavqa_sumo.study.reference import reference_for

    sim = process_simulator()
    rows = []
    for name in names:
        sc = load_scenario(name)
        e, o = sc.spec.ego, sc.spec.obstacle
        ref = reference_for(sim, sc, e.depart_pos_m.mid, e.depart_speed_mps.mid)
        contact = contact_point(sc, ref)
        start_s_m = float(ref.s_m[ref.maneuver_start_step])
        maneuver_speed = ref.speed_mps[ref.maneuver_start_step : ref.maneuver_end_step + 1]
        rows.append(
            {
                "scenario": sc.name,
                "question": sc.spec.maneuver.question,
                "maneuver": sc.spec.maneuver.kind,
                "ego route": " ".join(sc.ego_edges),
                "obstacle route": " ".join(sc.obstacle_edges),
                "ego start to maneuver [m]": f"{start_s_m:.1f}",
                "approach speed [m/s] (paper ~18)": f"{ref.speed_mps[: ref.maneuver_start_step + 1].mean():.1f}",
                "straight [s] (paper ~5)": f"{ref.maneuver_start_s:.2f}",
                "maneuver [s] (paper 2.5)": f"{ref.maneuver_end_s - ref.maneuver_start_s:.2f}",
                "speed in maneuver [m/s]": f"{maneuver_speed.min():.1f}",
                "max lateral acceleration [m/s^2] (paper <= ~4)": f"{ref.lateral_acceleration_mps2().max():.1f}",
                "after [s] (paper 2)": f"{ref.duration_s - ref.maneuver_end_s:.2f}",
                # the recording refuses a reference without one (ReferenceTrajectory.conflict_step)
                "conflict zone: footprint in the obstacle's lanes [m / s from start]": (
                    f"{ref.conflict_s_m:.1f} / {ref.conflict_time_s:.2f}"
                ),
                "contact point [s from start]": "never" if contact is None else f"{contact[0] * ref.step_s:.2f}",
                "conflict after maneuver start [m / s]": (
                    f"{ref.conflict_s_m - start_s_m:.1f} / {ref.conflict_time_s - ref.maneuver_start_s:.2f}"
                ),
                **_obstacle_start(sc, ref),
                "obstacle speed [m/s]": f"{o.speed_mps.low:g}-{o.speed_mps.high:g}",
            }
        )
    return rows


def _obstacle_start(sc, ref) -> dict:
    """The obstacle's start columns: its ranges, or (with an arrival gap) what the gap's ends derive at the
    middle of its speed range."""
    from dataclasses import replace

    from lavqa_sumo.scenario.schema import StartConditions
    from lavqa_sumo.study.arrival import arrival_start

    o, edge = sc.spec.obstacle, sc.obstacle_edges[0]
    on = f"on {edge} ({sc.edge_lengths_m[edge]:.1f} m)"
    if o.arrival_gap_s is None:
        return {
            "obstacle start [s]": f"{o.depart_time_s.low:g}-{o.depart_time_s.high:g}",
            "obstacle start pos [m]": f"{o.depart_pos_m.low:g}-{o.depart_pos_m.high:g} {on}",
        }
    base = StartConditions(ref.s_m[0], ref.speed_mps[0], 0.0, 0.0, o.speed_mps.mid)
    ends = [
        arrival_start(sc, ref, replace(base, obstacle_arrival_gap_s=g))
        for g in (o.arrival_gap_s.low, o.arrival_gap_s.high)
    ]
    return {
        "obstacle start [s]": " / ".join(f"{e.obstacle_depart_time_s:.2f}" for e in ends)
        + f" (arrival gap {o.arrival_gap_s.low:g} / {o.arrival_gap_s.high:g} s)",
        "obstacle start pos [m]": " / ".join(f"{e.obstacle_depart_pos_m:.1f}" for e in ends) + f" {on}",
    }
