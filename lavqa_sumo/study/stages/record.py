"""Record: the time series of a trial, and its result.

:class:`Record` keeps, per step, the true centre poses of the ego and the designated obstacle (NaN while
it is not in the network) and, as the trial's configuration asks, the obstacle's EKF estimate and
covariance, the LICP series and every other road user (:class:`~lavqa_sumo.study.stages.track.SeenUser`).
:meth:`Record.result` assembles the :class:`TrialResult`: the trial's row of ``trials.csv`` and its
arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.scenario.load import StartConditions
from lavqa_sumo.study.stages.sense import Sensed
from lavqa_sumo.study.stages.track import Tracks

__all__ = ["Record", "TrialResult"]

NAN3 = (np.nan, np.nan, np.nan)
NAN5 = np.full(5, np.nan)
NAN55 = np.full((5, 5), np.nan)


@dataclass
class TrialResult:
    """The outcome of one trial: ``row`` is its line of ``trials.csv``; the arrays are the time series."""

    row: dict
    start: StartConditions
    reference: ReferenceTrajectory
    ego_pose: np.ndarray = field(repr=False)
    """(K, 3) ego centre pose per step."""
    obstacle_pose: np.ndarray = field(repr=False)
    """(K, 3) obstacle centre pose per step, NaN while it is not in the network."""
    overlap: np.ndarray = field(repr=False)
    """(K,) bool: footprints overlap at that step."""
    distance_m: np.ndarray = field(repr=False)
    """(K,) footprint distance [m], NaN without obstacle."""
    estimate: np.ndarray | None = field(default=None, repr=False)
    """(K, 5) the EKF's state estimate per step (NaN before the obstacle is seen); with ``track``."""
    estimate_cov: np.ndarray | None = field(default=None, repr=False)
    """(K, 5, 5) its covariance."""
    risk_taus_s: tuple = ()
    licp: np.ndarray | None = field(default=None, repr=False)
    """(K, len(risk_taus_s)) LICP(t, tau) per step and latency (NaN where not evaluated)."""
    ego_commands: np.ndarray | None = field(default=None, repr=False)
    """(K - 1, 4) the ``PlaceEgo`` command of each step, ``(x, y, heading, speed)`` (for replays)."""
    others: list | None = field(default=None, repr=False)
    """Per step, a tuple of :class:`~lavqa_sumo.study.stages.track.SeenUser`: every road user but the ego
    and the designated obstacle; with ``TrialConfig.record_others``."""
    answer_timings: tuple = ()
    """``(asked, information, effect)`` steps of every operator answer that took effect: the step it
    was asked, the step of the newest observation behind it, the step it took effect (none without an
    operator)."""

    def series(self, name: str) -> np.ndarray:
        """A recorded series (``estimate``, ``estimate_cov``, ``licp``); an error where the trial's
        :class:`~lavqa_sumo.study.trial.TrialConfig` did not ask for it (``track``, ``risk_taus_s``)."""
        value = getattr(self, name)
        if value is None:
            raise ValueError(f"the trial did not record {name} (TrialConfig.track / risk_taus_s)")
        return value


class Record:
    """The series of one trial: ``track`` records the estimates, ``risk_taus_s`` the LICP series,
    ``others`` every other road user."""

    def __init__(self, track: bool, risk_taus_s: tuple, others: bool):
        self.track, self.risk_taus_s, self.others = bool(track), tuple(risk_taus_s), bool(others)
        self.ego_rows: list[tuple] = []
        self.obstacle_rows: list[tuple] = []
        self.estimate_rows: list = []
        self.estimate_cov_rows: list = []
        self.licp_rows: list = []
        self.other_rows: list = []
        self.ego_size: tuple | None = None
        self.obstacle_size: tuple | None = None
        """The sizes last seen (the vehicle types')."""

    def step(self, sensed: Sensed, tracks: Tracks | None, licp_row) -> None:
        self.ego_rows.append(sensed.ego.pose)
        self.ego_size = sensed.ego.size
        obs = sensed.obstacle
        if obs is not None:
            self.obstacle_size = obs.size
            self.obstacle_rows.append(obs.pose)
        else:
            self.obstacle_rows.append(NAN3)
        if tracks is not None:
            self.estimate_rows.append(tracks.mean5 if tracks.mean5 is not None else NAN5)
            self.estimate_cov_rows.append(tracks.cov5 if tracks.cov5 is not None else NAN55)
            if self.others and tracks.others is not None:
                self.other_rows.append(tracks.others.seen(sensed.users))
        if licp_row is not None:
            self.licp_rows.append(licp_row)

    def poses(self) -> tuple[np.ndarray, np.ndarray]:
        """``(ego_pose, obstacle_pose)``, (K, 3) each."""
        return np.asarray(self.ego_rows, dtype=float), np.asarray(self.obstacle_rows, dtype=float)

    def result(self, row: dict, start, reference, ego_pose, obstacle_pose, overlap, distance, commands) -> TrialResult:
        """The :class:`TrialResult` of the recorded series, with the trial's ``row``."""
        result = TrialResult(
            row,
            start,
            reference,
            ego_pose,
            obstacle_pose,
            overlap,
            distance,
            ego_commands=np.asarray(commands, dtype=float).reshape(-1, 4),
        )
        if self.others:
            result.others = self.other_rows
        if self.track:
            result.estimate = np.asarray(self.estimate_rows)
            result.estimate_cov = np.asarray(self.estimate_cov_rows)
        if self.risk_taus_s:
            result.risk_taus_s = self.risk_taus_s
            result.licp = np.asarray(self.licp_rows).reshape(len(ego_pose), len(self.risk_taus_s))
        return result
