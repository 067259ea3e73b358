"""The console's simulation process: trials in real time, with a person answering through the page.

libsumo links one SUMO into its process and is not safe across threads (``shared/notes/sumo.md``), so
the trials run in a process of their own (:func:`runner_main`), one at a time, while the server's
process keeps the page's connection. The two talk through two queues:

* commands to the runner: ``("run", RunRequest)``, ``("answer", HumanAnswer)``, ``("abort", reason)``,
  ``("stop", None)``;
* events from it: ``("ready", info)``, ``("message", dict)`` (a message for the page, as it is sent:
  ``map``, ``frame``, ``question``, ``withdraw``, ``answer_ack``), ``("row", dict)`` (a finished trial's
  row of ``trials.csv``), ``("aborted", reason)``, ``("failed", text)``.

Real time: step ``k`` is run no earlier than ``k * step_s * slowdown`` wall seconds after the trial's
first step (:class:`Pacer`); the trial's clock is the simulation's, so every time the trial records is in
simulation seconds, exactly as in a sweep. The view is the operator's: the frames the page draws are
sent with the uplink delay (half the network delay of the latest question), the scene at ``t`` with, in
the LAVQA view, the LICOM and LICP at ``t + tau``.
"""

from __future__ import annotations

import base64
import math
import queue as queue_mod
import statistics
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from lavqa_sumo.decision.human import HumanAnswer
from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.vqa import Question

__all__ = ["RunRequest", "ConsoleChannel", "Pacer", "TrialAborted", "runner_main", "FRAME_STEPS", "LICOM_STEPS"]

FRAME_STEPS = 5
"""A frame for the page every 5 steps (20 per second at 0.01 s)."""
LICOM_STEPS = 10
"""The LAVQA view's LICOM every 10 steps (10 per second)."""
LICOM_CELL_M = 0.5
LICOM_CELLS = 120
"""The LICOM covers 120 x 120 cells of 0.5 m (60 m) around the ego's conflict point."""
VIEW_MARGIN_M = 8.0
"""The page's view: the ego's path from its approach window on and the LICOM's grid, this much around."""
EXPECTED_LICOM_NODES = 9
"""The expected map's quadrature nodes in the console (the sweep's figures use 33: 9 are within 0.035 at
sigma 0.5, and keep a map within 25 ms, so the view stays in real time)."""
RESPONSE_PRIOR_S = 1.0
"""The LAVQA view's expected response before the person has answered anything [s]."""


@dataclass(frozen=True)
class RunRequest:
    """One trial for the runner: which, in which view, under which latency."""

    position: int
    """1-based place in the study's order."""
    of: int
    trial: int
    seed: int
    method: str
    """``human_baseline`` or ``human_lavqa``."""
    network: LatencyModel
    slowdown: float
    responses_ms: tuple[float, ...] = ()
    """The person's response times so far in this study (the LAVQA view's expected response)."""
    clock_offset_ms: float = math.nan
    clock_rtt_ms: float = math.nan
    licom: str = "tau"
    """The LAVQA view's map: ``"tau"`` (the LICOM at t + tau) or ``"expected"`` (the expected LICOM and
    LICP over the delay: the network's distribution plus the expected response)."""


class TrialAborted(Exception):
    """The page went away (or asked to stop) in the middle of a trial: it is not recorded."""


class Pacer:
    """Holds step ``k`` until ``k * step_s * slowdown`` wall seconds after step 0; records how far
    behind the simulation fell (a step slower than real time).

    A step run more than one step late moves the schedule on (the later steps are paced from it): the
    simulation never runs faster than real time to catch up. A burst of steps after a stall (a starved
    process, a page of the LICOM) would show the person the scene fast-forwarded and bring the
    simulation to an answer's effect time before the answer, sent at the person's real pace, can reach
    it (the same reason a slow-down below 1 is refused). A lag within one step is caught up, so the
    simulation's clock does not drift behind the wall's by the sleeps' own overshoot."""

    def __init__(self, step_s: float, slowdown: float, clock=time.perf_counter, sleep=time.sleep):
        self.step_s, self.slowdown = float(step_s), float(slowdown)
        self.clock, self.sleep = clock, sleep
        self.t0: float | None = None
        self.max_lag_s = 0.0
        self.max_lag_step = 0
        self.behind_steps = 0
        """Steps run more than one step late."""
        self.slip_s = 0.0
        """How far the schedule moved on: the simulation's clock behind the wall's at the end [s]."""

    def wait(self, k: int) -> None:
        now = self.clock()
        if self.t0 is None:
            self.t0 = now - k * self.step_s * self.slowdown
        target = self.t0 + k * self.step_s * self.slowdown
        if target > now:
            self.sleep(target - now)
        else:
            lag = now - target
            if lag > self.step_s:
                self.behind_steps += 1
                self.t0 += lag  # this step is the schedule's new start: no burst to catch up
                self.slip_s += lag
            if lag > self.max_lag_s:
                self.max_lag_s, self.max_lag_step = lag, k


class _Delay:
    """The delay the LAVQA view accounts for: the network's distribution shifted by the expected
    response (the ``nodes`` :func:`~lavqa_sumo.risk.licom.expected_collision_map` integrates over)."""

    def __init__(self, network: LatencyModel, response_s: float):
        self.network, self.response_s = network, float(response_s)

    @property
    def median_s(self) -> float:
        return self.network.median_s + self.response_s

    def nodes(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        taus, weights = self.network.nodes(n)
        return taus + self.response_s, weights


class ConsoleChannel:
    """The runner's side of the link to the person (a :class:`~lavqa_sumo.decision.human.HumanChannel`).

    A question asked at step ``k`` with an uplink of ``u`` steps is sent to the page at step ``k + u``
    (:meth:`tick`); answers and aborts are read from the command queue each step."""

    def __init__(self, commands, emit, step_s: float, network: LatencyModel, responses_ms=()):
        self.commands, self.emit, self.step_s = commands, emit, float(step_s)
        self.network = network
        self.scheduled: list[tuple[int, dict]] = []
        self.received: list[HumanAnswer] = []
        self.uplink_steps = int(round(0.5 * network.median_s / step_s))
        """The uplink of the latest question (the frames' delay)."""
        rs = [r for r in responses_ms if math.isfinite(r)]
        self.expected_response_s = statistics.median(rs) / 1000.0 if rs else RESPONSE_PRIOR_S
        self.tau_s = network.lavqa_tau_s + self.expected_response_s

    def lavqa_tau_s(self) -> float:
        """Network (its ``lavqa_quantile`` quantile) plus the person's median response so far in the
        study (:data:`RESPONSE_PRIOR_S` before the first answer)."""
        return self.tau_s

    def ask(self, question: Question, step: int, uplink_steps: int, info: dict) -> None:
        self.uplink_steps = int(uplink_steps)
        msg = {
            "type": "question",
            "id": question.question_id,
            "text": question.text,
            "options": list(question.answers),
            "asked_s": round(step * self.step_s, 6),
            "network_ms": info.get("network_ms"),
        }
        self.scheduled.append((step + int(uplink_steps), msg))

    def acknowledge(self, question_id: int, effect_s: float, response_s: float) -> None:
        self.emit(
            {"type": "answer_ack", "id": question_id, "effect_s": effect_s, "response_ms": round(response_s * 1e3, 3)}
        )

    def withdraw(self, question_id: int, reason: str) -> None:
        before = len(self.scheduled)
        self.scheduled = [(k, m) for k, m in self.scheduled if m["id"] != question_id]
        if len(self.scheduled) == before:  # already on screen
            self.emit({"type": "withdraw", "id": question_id, "reason": reason})

    def tick(self, step: int) -> None:
        """Send the questions due at ``step``; read the answers (an abort raises :class:`TrialAborted`)."""
        due = [m for k, m in self.scheduled if k <= step]
        if due:
            self.scheduled = [(k, m) for k, m in self.scheduled if k > step]
            for m in due:
                self.emit({**m, "shown_s": round(step * self.step_s, 6), "emitted_ms": time.time() * 1000.0})
        while True:
            try:
                kind, payload = self.commands.get_nowait()
            except queue_mod.Empty:
                break
            if kind == "answer":
                self.received.append(payload)
            elif kind in ("abort", "stop"):
                raise TrialAborted(str(payload or kind))

    def answers(self) -> list[HumanAnswer]:
        out, self.received = self.received, []
        return out


def _pose_dict(x, y, h, size, speed) -> dict:
    return {
        "x": round(float(x), 3),
        "y": round(float(y), 3),
        "heading_rad": round(float(h), 4),
        "length_m": float(size[0]),
        "width_m": float(size[1]),
        "speed_mps": round(float(speed), 3),
    }


class _View:
    """The operator's view of one trial: the page's frames (delayed by the uplink), and the LICOM."""

    def __init__(
        self,
        scenario,
        channel: ConsoleChannel,
        emit,
        lavqa: bool,
        step_s: float,
        approach_s: float = 3.0,
        expected: bool = False,
    ):
        self.scenario, self.channel, self.emit, self.lavqa, self.step_s = scenario, channel, emit, lavqa, step_s
        self.approach_s = float(approach_s)
        self.expected = bool(expected)
        network, response = (channel.network, channel.expected_response_s) if channel else (LatencyModel.fixed(0), 0)
        self.delay = _Delay(network, response)
        """What the expected map and figure integrate over (with ``expected``)."""
        self.frames: deque[tuple[int, dict]] = deque()
        self.poses: Any = None
        self.grid: Any = None
        self.licom_s = 0.0
        self.licoms = 0

    def start(self, ref) -> None:
        from lavqa_sumo.risk.licom import GridSpec, lane_poses
        from lavqa_sumo.sim.network import lane_shapes

        sc = self.scenario
        lanes = lane_shapes(sc.network, sc.ego_type.vclass)
        k = ref.conflict_step if ref.conflict_step is not None else ref.maneuver_start_step
        cx, cy = (round(float(v) / LICOM_CELL_M) * LICOM_CELL_M for v in ref.pose[k, :2])
        self.grid = GridSpec.centred(cx, cy, LICOM_CELL_M, LICOM_CELLS, LICOM_CELLS)
        if self.lavqa:
            self.poses = lane_poses(lanes, self.grid)
        # the view: the ego's path from its approach window on (when it asks), and the LICOM's grid
        first = max(0, ref.maneuver_start_step - int(round(self.approach_s / self.step_s)))
        xy = ref.pose[first:, :2]
        span = LICOM_CELLS * LICOM_CELL_M
        lo = np.minimum(xy.min(axis=0), (self.grid.x_min_m, self.grid.y_min_m)) - VIEW_MARGIN_M
        hi = np.maximum(xy.max(axis=0), (self.grid.x_min_m + span, self.grid.y_min_m + span)) + VIEW_MARGIN_M
        shown = []
        for shape, width in lanes:  # the lanes in the view (all of them for a small network)
            if ((shape >= lo) & (shape <= hi)).all(axis=1).any():
                shown.append({"shape": np.round(shape, 2).tolist(), "width_m": float(width)})
        self.emit({"type": "map", "bounds": [*map(float, lo), *map(float, hi)], "lanes": shown})

    def step(self, view) -> None:
        k = view.k
        if k % FRAME_STEPS == 0:
            self.frames.append((k, self._frame(view)))
        while self.frames and self.frames[0][0] + self.channel.uplink_steps <= k:
            self.emit(self.frames.popleft()[1])

    def _frame(self, view) -> dict:
        ego = view.ego
        frame = {
            "type": "frame",
            "t_s": round(view.k * self.step_s, 3),
            "ego": _pose_dict(ego.x_m, ego.y_m, ego.heading_rad, ego.size, view.state.v_mps),
            "tracks": [
                {
                    "id": uid,
                    **_pose_dict(m[0], m[1], m[2], size, m[3]),
                    "cov": [round(float(P[0, 0]), 5), round(float(P[0, 1]), 5), round(float(P[1, 1]), 5)],
                }
                for uid, m, P, size in view.tracks
            ],
            "licp": None,
            "tau_s": None,
            "licom": None,
        }
        if self.lavqa and view.tracks:
            tau = self.channel.lavqa_tau_s()
            frame["tau_s"] = round(tau, 3)
            if self.expected:
                frame["tau_s"] = round(self.delay.median_s, 3)
                frame["expected"] = True
                taus, weights = self.delay.nodes(EXPECTED_LICOM_NODES)
                p = sum(w * view.scene.risk(float(t), view.plan) for t, w in zip(taus, weights))
                frame["licp"] = round(float(p), 4)
            else:
                frame["licp"] = round(float(view.scene.risk(tau, view.plan)), 4)
            if view.k % LICOM_STEPS == 0 and view.users is not None and self.poses is not None:
                frame["licom"] = self._licom(view, tau)
        return frame

    def _licom(self, view, tau: float) -> dict:
        from lavqa_sumo.risk.licom import expected_collision_map, latency_induced_collision_map

        sc = self.scenario
        t0 = time.perf_counter()
        ego_size = (sc.ego_type.length_m, sc.ego_type.width_m)
        if self.expected:
            taus, _ = self.delay.nodes(EXPECTED_LICOM_NODES)
            obstacles = [u.get() for u in view.users(float(taus.max()) + 5.0)]
            m = expected_collision_map(
                obstacles,
                self.delay,
                self.poses,
                ego_size,
                n_nodes=EXPECTED_LICOM_NODES,
                prediction=sc.spec.prediction,
            )
        else:
            obstacles = [u.get() for u in view.users(tau + 5.0)]  # generous: the map covers 60 m
            m = latency_induced_collision_map(obstacles, tau, self.poses, ego_size, prediction=sc.spec.prediction)
        self.licom_s += time.perf_counter() - t0
        self.licoms += 1
        v = m.values
        b = np.where(np.isnan(v), 255, np.clip(np.round(np.nan_to_num(v) * 254), 0, 254)).astype(np.uint8)
        g = self.grid
        return {
            "x_min_m": g.x_min_m,
            "y_min_m": g.y_min_m,
            "cell_m": g.cell_m,
            "nx": g.nx,
            "ny": g.ny,
            "values_b64": base64.b64encode(b.tobytes()).decode("ascii"),
        }


def run_request(scenario, request: RunRequest, commands, emit, simulator=None, operator=None) -> dict:
    """Run one trial of ``request`` in real time; returns its row of ``trials.csv``. Raises
    :class:`TrialAborted` when the page goes away."""
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import STEP_S, TrialConfig, run_trial

    step_s = STEP_S
    channel = ConsoleChannel(commands, emit, step_s, request.network, request.responses_ms)
    lavqa = request.method == "human_lavqa"
    operator = operator or OperatorSpec()
    view = _View(scenario, channel, emit, lavqa, step_s, operator.approach_s, expected=request.licom == "expected")
    pacer = Pacer(step_s, request.slowdown)

    def on_step(v) -> None:
        if v.k == 0:
            view.start(v.reference)
            emit(
                {
                    "type": "trial",
                    "index": request.position,
                    "of": request.of,
                    "trial": request.trial,
                    "view": "lavqa" if lavqa else "baseline",
                }
            )
        pacer.wait(v.k)
        channel.tick(v.k)
        view.step(v)

    config = TrialConfig(
        method=request.method,
        latency_ms=request.network.median_s * 1000.0,
        trial=request.trial,
        seed=request.seed,
        operator=operator,
        latency=request.network,
        human=channel,
        on_step=on_step,
    )
    row = run_trial(simulator or process_simulator(), scenario, config).row
    row.update(
        position=request.position,
        view="lavqa" if lavqa else "baseline",
        network=request.network.describe(),
        slowdown=request.slowdown,
        lavqa_tau_ms=round(channel.tau_s * 1000.0, 3) if lavqa else math.nan,
        licom_view=request.licom if lavqa else "",
        clock_offset_ms=request.clock_offset_ms,
        clock_rtt_ms=request.clock_rtt_ms,
        max_pacing_lag_ms=round(pacer.max_lag_s * 1000.0, 3),
        max_pacing_lag_at_s=round(pacer.max_lag_step * step_s, 3),
        steps_behind=pacer.behind_steps,
        pacing_slip_ms=round(pacer.slip_s * 1000.0, 3),
    )
    return row


def _warm_up(scenario) -> None:
    """One trial of the simulated LAVQA operator, as fast as it runs, with a LICOM on the way: the
    compiled kernels load (and SUMO's files are read) before the first real-time trial, not during it."""
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    view = _View(scenario, None, lambda msg: None, True, 0.01)  # type: ignore[arg-type]
    done: list[int] = []

    def on_step(v) -> None:
        if v.k == 0:
            view.start(v.reference)
        if not done and v.tracks and v.users is not None:
            view._licom(v, 1.0)
            done.append(v.k)

    run_trial(
        process_simulator(), scenario, TrialConfig("lavqa", 300.0, 0, trial_seed(0, scenario.name, 0), on_step=on_step)
    )


def runner_main(scenario_ref: str, commands, events, operator=None) -> None:
    """The simulation process: load the scenario, then run trials as they are asked for."""
    from lavqa_sumo.scenario.load import load_scenario

    try:
        scenario = load_scenario(scenario_ref)
        from lavqa_sumo.sim.sumo import process_simulator

        process_simulator()
    except Exception as exc:  # reported to the server, which says it in one line
        events.put(("failed", f"{type(exc).__name__}: {exc}"))
        return
    _warm_up(scenario)
    events.put(("ready", {"scenario": scenario.name}))

    def emit(msg: dict) -> None:
        events.put(("message", msg))

    while True:
        kind, payload = commands.get()
        if kind == "stop":
            return
        if kind != "run":
            continue  # an answer or abort between trials
        try:
            row = run_request(scenario, payload, commands, emit, operator=operator)
        except TrialAborted as exc:
            events.put(("aborted", str(exc)))
            if str(exc) == "stop":
                return
            continue
        except Exception as exc:  # a failed trial is reported, the runner goes on
            events.put(("failed", f"{type(exc).__name__}: {exc}"))
            continue
        events.put(("row", row))
