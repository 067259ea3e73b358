"""Track: the EKFs of the road users the ego senses.

:class:`Track` keeps one :class:`~lavqa_sumo.risk.ekf.CTRVTracker` for the designated obstacle
(born when it enters the network, retired when it leaves) and, with ``others``, one for every other
road user within sensor range (association by SUMO id; born when it comes into range, retired when it
leaves). Each step it hands on a :class:`Tracks`: the estimates, and ``users(within_s)``, the tracks
that could reach the ego within ``within_s`` (what the risk is evaluated against). Pedestrians are
predicted at constant velocity, vehicles and cyclists along the road network (map matching is done
only when a risk asks, :class:`LazyTracked`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, NamedTuple

import numpy as np

from lavqa_sumo.risk.licp import TrackedObstacle
from lavqa_sumo.study.stages.sense import OBSTACLE_ID, Sensed

if TYPE_CHECKING:
    from lavqa_sumo.risk.ekf import CTRVTracker, HarnessTracker

    Tracker = CTRVTracker | HarnessTracker

__all__ = ["LazyTracked", "OtherTracks", "SeenUser", "Track", "Tracks"]


@dataclass(frozen=True)
class SeenUser:
    """A road user other than the ego and the designated obstacle at one step: its true footprint and,
    when it is in sensor range, its track."""

    user_id: str
    vclass: str
    pose: tuple
    """``(x_m, y_m, heading_rad)`` of its centre, the truth."""
    size: tuple
    """``(length_m, width_m)``."""
    estimate: np.ndarray | None = None
    """(5,) its EKF state, None out of sensor range."""
    estimate_cov: np.ndarray | None = None

    def tracked(self, graph) -> TrackedObstacle | None:
        """Its track as the risk saw it in the trial (None out of sensor range)."""
        if self.estimate is None:
            return None
        return LazyTracked(self.estimate, self.estimate_cov, self.size, graph, self.vclass != "pedestrian").get()


class LazyTracked:
    """The tracker's state at one step; its map-matched paths are looked up only if the risk is asked."""

    def __init__(self, mean5, cov5, size, graph, on_roads: bool = True):
        self.mean5, self.cov5, self.size, self._graph = mean5, cov5, size, graph
        self._tracked: TrackedObstacle | None = None
        self.on_roads = on_roads
        """False for a pedestrian: predicted at constant velocity, not along the road network."""

    def get(self) -> TrackedObstacle:
        if self._tracked is None:
            lane = self._graph.match(*self.mean5[:3]) if self.on_roads else None
            self._tracked = TrackedObstacle(self.mean5, self.cov5, self.size, self._graph.paths(lane) if lane else ())
        return self._tracked


def new_tracker(z, spec) -> Tracker:
    """An EKF started from the observation ``z``, with ``spec``'s perception and tracking. filterpy is
    imported here, when a trial first tracks, so that importing the stages (every command does, to parse
    its input) does not import it and scipy.stats with it (about 1 s)."""
    from lavqa_sumo.risk.ekf import make_tracker

    return make_tracker(z, spec.perception, spec.tracking)  # spec.tracking.model: ours or the harness's


BATCH_TRACKERS = 4
"""From this many other road users' trackers on, :meth:`OtherTracks.update` steps them in one call."""


class OtherTracks:
    """One EKF for every road user other than the designated obstacle within sensor range."""

    def __init__(self, spec, graph) -> None:
        self.spec, self.graph = spec, graph
        self.trackers: dict[str, Tracker] = {}
        self.info: dict[str, tuple] = {}
        """Road user id -> ``(size, vclass)``."""
        self._halves: dict[tuple, float] = {}

    def update(self, z_others, step_s: float) -> None:
        """Steps (or starts) the tracker of each observed ``(user, z)``; retires those not observed. Many
        trackers are stepped in one compiled call (:func:`~lavqa_sumo.risk.tracking.ctrv_ekf_batch`, each
        row the bits of its own step)."""
        seen = set()
        stepped: list = []
        for u, z in z_others:
            uid = u.vehicle_id
            tr = self.trackers.get(uid)
            if tr is None:
                self.trackers[uid] = new_tracker(z, self.spec)
            else:
                stepped.append((tr, z))
            self.info[uid] = (u.size, u.vclass)
            seen.add(uid)
        if len(stepped) >= BATCH_TRACKERS and stepped[0][0].compiled:  # all made by new_tracker from one spec
            from lavqa_sumo.risk.ekf import step_trackers

            step_trackers([tr for tr, _ in stepped], [z for _, z in stepped], step_s)
        else:
            for tr, z in stepped:
                tr.step(z, step_s)
        for uid in [uid for uid in self.trackers if uid not in seen]:
            del self.trackers[uid]

    def seen(self, users) -> tuple[SeenUser, ...]:
        """Every road user but the designated obstacle, with its track where it has one."""
        out = []
        for u in users:
            if u.vehicle_id == OBSTACLE_ID:
                continue
            tr = self.trackers.get(u.vehicle_id)
            out.append(
                SeenUser(
                    u.vehicle_id,
                    u.vclass,
                    u.pose,
                    u.size,
                    None if tr is None else tr.x.copy(),
                    None if tr is None else tr.P.copy(),
                )
            )
        return tuple(out)

    def relevant(self, ego_xy, ego_speed_mps: float, ego_size, within_s: float) -> list[LazyTracked]:
        """The tracks that could reach the ego within ``within_s`` (a prefilter on distance and speeds),
        so the risk's cost grows with the road users that matter, not with the network."""
        if not self.trackers:
            return []
        reach_ego = 0.5 * float(np.hypot(*ego_size))
        ids = list(self.trackers)
        x = np.array([self.trackers[u].x for u in ids])  # (N, 5)
        half = np.array([self._half_diagonal(self.info[u][0]) for u in ids])
        # elementwise as one at a time: the same users pass
        gap = np.hypot(x[:, 0] - ego_xy[0], x[:, 1] - ego_xy[1]) - reach_ego - half
        keep = ~(gap > (np.maximum(x[:, 3], 0.0) + ego_speed_mps) * within_s + 1.0)
        out = []
        for i in np.flatnonzero(keep).tolist():
            uid = ids[i]
            tr, (size, vclass) = self.trackers[uid], self.info[uid]
            out.append(LazyTracked(tr.x.copy(), tr.P.copy(), size, self.graph, on_roads=vclass != "pedestrian"))
        return out

    def _half_diagonal(self, size) -> float:
        half = self._halves.get(size)
        if half is None:
            half = self._halves[size] = 0.5 * float(np.hypot(*size))
        return half

    def closest(self, ego_xy) -> str:
        """The id of the tracked road user closest to ``ego_xy`` (there must be one; the first of equals),
        the distances in one array (elementwise, the same as one at a time)."""
        ids = list(self.trackers)
        xy = np.array([self.trackers[u].x[:2] for u in ids])
        return ids[int(np.argmin(np.hypot(xy[:, 0] - ego_xy[0], xy[:, 1] - ego_xy[1])))]


class Tracks(NamedTuple):
    """What the trackers know at one step."""

    mean5: np.ndarray | None
    """The designated obstacle's EKF state (None while it is not in the network)."""
    cov5: np.ndarray | None
    obstacle: LazyTracked | None
    """Its track for the risk (None without it, or without a road graph to predict along)."""
    others: OtherTracks | None
    """The other road users' tracks (None when they are not tracked)."""

    @property
    def any(self) -> bool:
        """Whether anybody is tracked."""
        return self.mean5 is not None or bool(self.others and self.others.trackers)

    def users(self, ego, v_mps: float) -> Callable[[float], list]:
        """``users(within_s)``: the designated obstacle's track and every other that could reach the ego
        (at its pose ``ego``, speed ``v_mps``) within ``within_s``."""
        obstacle, others = self.obstacle, self.others

        def users(within_s: float) -> list:
            out = [obstacle] if obstacle is not None else []
            if others is not None:
                out += others.relevant((ego.x_m, ego.y_m), v_mps, ego.size, within_s)
            return out

        return users

    def listing(self, obstacle_size) -> tuple:
        """``(id, mean5, cov5, size)`` of every tracked road user, the designated obstacle first."""
        out: list[tuple] = []
        if self.mean5 is not None and obstacle_size is not None:
            out.append((OBSTACLE_ID, self.mean5, self.cov5, obstacle_size))
        if self.others is not None:
            out += [(u, t.x, t.P, self.others.info[u][0]) for u, t in self.others.trackers.items()]
        return tuple(out)


class Track:
    """The EKFs of a trial: the designated obstacle's, and the others' when ``others``; ``graph`` (the
    network's :class:`~lavqa_sumo.sim.network.RoadGraph`, or None) is what the tracks are predicted
    along."""

    def __init__(self, spec, graph, others: bool, step_s: float):
        self.spec, self.graph, self.step_s = spec, graph, float(step_s)
        self.tracker: Tracker | None = None
        self.others = OtherTracks(spec, graph) if others else None

    def step(self, sensed: Sensed) -> Tracks:
        obs = sensed.obstacle
        if obs is None:
            self.tracker = None
        elif self.tracker is None:
            self.tracker = new_tracker(sensed.z_obstacle, self.spec)
        else:
            self.tracker.step(sensed.z_obstacle, self.step_s)
        if self.others is not None:
            self.others.update(sensed.z_others, self.step_s)
        tr = self.tracker
        if tr is None or obs is None:
            return Tracks(None, None, None, self.others)
        # the tracker replaces its x and P each step, never writes into them: no copies needed
        lazy = LazyTracked(tr.x, tr.P, obs.size, self.graph) if self.graph is not None else None
        return Tracks(tr.x, tr.P, lazy, self.others)
