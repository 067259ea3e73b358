"""libsumo behind the :mod:`lavqa_sumo.simulator` boundary: the only module that imports libsumo.

One simulation per process (libsumo links SUMO into the process); trials run one after another with
``close()`` and ``start()``. SUMO errors become :class:`~lavqa_sumo.simulator.SimulationError` with SUMO's
own message (read back from its error log), so they can cross process boundaries.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from lavqa_sumo.sim.boundary import (
    EGO_ID,
    ChangeLane,
    EgoCommand,
    PlaceEgo,
    SimulationError,
    SSMConflict,
    SSMResult,
    SumoCollision,
    TrialSetup,
    VehicleState,
    World,
)

__all__ = [
    "SumoSimulator",
    "SumoSimulation",
    "sumo_options",
    "setup_options",
    "process_simulator",
    "raw_replay",
    "parse_ssm",
    "warmup_state_key",
    "make_warmup_state",
    "WARMUP_SAVE_OPTIONS",
]

# speedMode 32: all of SUMO's safety checks off, so the vehicle holds the commanded speed regardless of
# other vehicles, junction right of way or red lights (../shared/notes/sumo.md, "Forcing a real conflict").
SPEED_MODE_IGNORE_ALL = 32
# speedMode 23 for the ego recording its reference (the autopilot): SUMO's safe speed, acceleration and
# deceleration limits and red lights, but not right of way at intersections (bit 8 off): its approach
# does not slow for a minor link, since deciding that is the operator's job (issue 12, item 5).
SPEED_MODE_AUTOPILOT = 23
LANE_CHANGE_MODE_TRACI_ONLY = 0
# laneChangeMode 1: SUMO's strategic lane changes only (to stay on a lane that leads along the route)
LANE_CHANGE_MODE_STRATEGIC = 1
# moveToXY keepRoute=2: place the vehicle exactly at the given position, even between lanes.
KEEP_ROUTE_EXACT = 2


def sumo_options(step_s: float, seed: int, lane_change_duration_s: float) -> list[str]:
    """SUMO options of every trial (also written into each scenario's ``.sumocfg``)."""
    return [
        "--step-length",
        f"{step_s:g}",
        "--seed",
        str(int(seed)),
        "--lanechange.duration",
        f"{lane_change_duration_s:g}",
        "--collision.check-junctions",
        "true",
        "--collision.action",
        "warn",
        "--collision.mingap-factor",
        "0",
        "--time-to-teleport",
        "-1",
        "--no-step-log",
        "true",
    ]


def setup_options(setup: TrialSetup) -> list[str]:
    """SUMO's options for a trial's network, routes, additional files and the settings of
    :func:`sumo_options` (no output or state options)."""
    return [
        "-n",
        str(setup.network),
        "-r",
        ",".join(str(r) for r in (setup.routes, *setup.extra_routes)),
        *(["-a", ",".join(str(a) for a in setup.additional)] if setup.additional else []),
        *sumo_options(setup.step_s, setup.seed, setup.lane_change_duration_s),
        "--no-warnings",
        "true",
    ]


def _ssm_number(elements, attr: str) -> float:
    """An attribute of the first of a conflict's ``minTTC``/``maxDRAC``/``PET`` children as a float:
    NaN where the child is absent or SUMO wrote ``NA``."""
    if not elements:
        return math.nan
    raw = elements[0].getAttributeSecure(attr, "NA")
    try:
        return float(raw)
    except (TypeError, ValueError):  # "NA": the measure is not defined for this encounter
        return math.nan


def parse_ssm(path: str | Path, ego_id: str = EGO_ID, time_offset_s: float = 0.0) -> SSMResult:
    """The conflicts of ``ego_id`` in an SSM device output file, read with sumolib; times become trial
    times (SUMO's time minus ``time_offset_s``). A missing or empty file is no conflict."""
    import sumolib  # deferred, like libsumo

    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        return SSMResult()
    out = []
    for c in sumolib.xml.parse(str(path), "conflict"):
        if c.getAttributeSecure("ego", "") != ego_id:
            continue
        ttc, drac, pet = (getattr(c, name, None) for name in ("minTTC", "maxDRAC", "PET"))
        out.append(
            SSMConflict(
                foe=c.getAttributeSecure("foe", ""),
                begin_s=float(c.getAttributeSecure("begin", "nan")) - time_offset_s,
                end_s=float(c.getAttributeSecure("end", "nan")) - time_offset_s,
                min_ttc_s=_ssm_number(ttc, "value"),
                min_ttc_time_s=_ssm_number(ttc, "time") - time_offset_s,
                max_drac_mps2=_ssm_number(drac, "value"),
                max_drac_time_s=_ssm_number(drac, "time") - time_offset_s,
                pet_s=_ssm_number(pet, "value"),
                pet_time_s=_ssm_number(pet, "time") - time_offset_s,
            )
        )
    return SSMResult(tuple(out))


# Saving a warm-up's state (issue 25, item 5; benchmarks/warmup_state.py): the random number generators
# too, and 30 decimals, so vehicles' positions and speeds are read back bit for bit (the default, 2
# decimals, moves them). Only given to the run that saves; they change nothing else.
WARMUP_SAVE_OPTIONS = (
    "--save-state.rng",
    "true",
    "--save-state.transportables",
    "true",
    "--save-state.precision",
    "30",
)
_FILE_DIGESTS: dict[tuple[str, int, int], str] = {}


def _file_digest(path: Path) -> str:
    """sha256 of a file's contents, once per process per (path, size, mtime)."""
    st = os.stat(path)
    key = (str(Path(path).resolve()), st.st_size, st.st_mtime_ns)
    digest = _FILE_DIGESTS.get(key)
    if digest is None:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        digest = _FILE_DIGESTS[key] = h.hexdigest()
    return digest


def warmup_state_key(setup: TrialSetup, options: list[str]) -> str:
    """The name of a warm-up's saved state: a hash of everything that determines it (SUMO's version, the
    network, route and additional files' paths and contents, the warm-up's length and ``options``, the
    command line without its per-run files: seed, step, lane changes)."""
    h = hashlib.sha256()
    h.update(str(_libsumo().getVersion()).encode())
    for f in (setup.network, setup.routes, *setup.extra_routes, *setup.additional):
        h.update(f"{Path(f).resolve()}\0{_file_digest(Path(f))}\0".encode())
    h.update(repr((float(setup.warmup_s), list(options))).encode())
    return h.hexdigest()[:40]


def _inexact_state(ls) -> str:
    """Why SUMO's saved state would not restart this simulation exactly ("" if it would), measured in
    benchmarks/warmup_state.py: a person's position is written to 6 significant digits, and a vehicle in
    the middle of a lane change (``--lanechange.duration``) loses the manoeuvre (it is put back on its
    lane's centre)."""
    walking = len(ls.person.getIDList())  # getIDCount() also counts the loaded ones yet to depart
    if walking:
        return f"{walking} persons walking"
    changing = [v for v in ls.vehicle.getIDList() if ls.vehicle.getLateralLanePosition(v) != 0.0]
    if changing:
        return f"{len(changing)} vehicles changing lanes"
    return ""


def make_warmup_state(args: list[str], warmup_s: float, path: Path) -> None:
    """Step a warm-up in a fresh process (``python -m lavqa_sumo.sim.sumo``) and save its state as
    ``path``, or, if SUMO's state would not restore it exactly (:func:`_inexact_state`), write the reason
    as ``<key>.inexact`` beside it. A fresh process because libsumo's saved random number generator
    states are right only in a process's first simulation (measured: a state saved in a later one
    restarts the flows' draws elsewhere). Written under a temporary name and renamed into place: a
    reader never sees half a file, and two processes making the same state both leave a usable one."""
    import subprocess
    import sys

    path.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "lavqa_sumo.sim.sumo", f"{warmup_s!r}", str(path), "--", *args]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        lines = [ln for ln in (done.stderr or "").splitlines() if ln.strip()]
        raise SimulationError(f"SUMO: the warm-up's state was not made: {lines[-1] if lines else done.returncode}")


def _make_warmup_state_here(args: list[str], warmup_s: float, path: Path) -> None:
    """:func:`make_warmup_state`'s process: the first (and only) simulation of this process."""
    ls = _libsumo()
    stem = path.name.removesuffix(".xml.gz")
    ls.start([*args, *WARMUP_SAVE_OPTIONS])
    try:
        ls.simulationStep(float(warmup_s))
        why = _inexact_state(ls)
        fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=".tmp" if why else ".xml.gz", dir=path.parent)
        os.close(fd)
        try:
            if why:
                Path(tmp).write_text(why + "\n", encoding="utf-8")
                os.replace(tmp, path.parent / f"{stem}.inexact")
            else:
                ls.simulation.saveState(tmp)
                os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    finally:
        ls.close()


def _pick_atan2():
    """``math.atan2`` where it gives numpy's ``arctan2`` bits on a seeded probe of the headings the boundary
    converts (a build whose numpy calls the C library's ``atan2``: a tenth of the cost of numpy's ufunc on
    two floats), else numpy's own (a build with its own vectorised ``arctan2``, which can differ in the
    last bit): the boundary's poses are then bit for bit :mod:`lavqa_sumo.risk.geometry`'s either way."""
    h = np.radians(90.0 - np.random.default_rng(20261222).uniform(-360.0, 720.0, 4096))
    s, c = np.sin(h), np.cos(h)
    ref = np.arctan2(s, c)
    if all(math.atan2(a, b) == r for a, b, r in zip(s.tolist(), c.tolist(), ref.tolist())):
        return math.atan2
    return lambda y, x: float(np.arctan2(y, x))


_arctan2 = _pick_atan2()
_radians, _sin, _cos = math.radians, math.sin, math.cos
_tuple_new = tuple.__new__


def _centre_pose(x_front_m: float, y_front_m: float, angle_deg: float, length_m: float) -> tuple[float, float, float]:
    """``(heading_rad, x_m, y_m)`` of the rectangle centre from SUMO's front bumper and compass angle:
    :func:`~lavqa_sumo.risk.geometry.compass_to_heading` then
    :func:`~lavqa_sumo.risk.geometry.front_to_centre` in scalar arithmetic, bit for bit the same (a test
    checks it; :func:`_pick_atan2` keeps numpy's ``arctan2`` bits), at a fifth of the cost of numpy's 0-d
    arrays. :meth:`SumoSimulation._advance` inlines it, for every road user every step."""
    h = _radians(90.0 - angle_deg)
    heading = _arctan2(_sin(h), _cos(h))
    half = 0.5 * length_m
    return heading, x_front_m - half * _cos(heading), y_front_m - half * _sin(heading)


def _front_pose(x_m: float, y_m: float, heading_rad: float, length_m: float) -> tuple[float, float, float]:
    """``(x_front_m, y_front_m, angle_deg)`` for SUMO from a centre pose: the inverse of
    :func:`_centre_pose` (:func:`~lavqa_sumo.risk.geometry.centre_to_front` and
    :func:`~lavqa_sumo.risk.geometry.heading_to_compass` in scalar arithmetic, bit for bit the same:
    Python's float ``%`` is numpy's ``mod``, the C library's ``fmod`` with the divisor's sign)."""
    half = 0.5 * length_m
    return (
        x_m + half * _cos(heading_rad),
        y_m + half * _sin(heading_rad),
        (90.0 - math.degrees(heading_rad)) % 360.0,
    )


def _libsumo():
    import libsumo  # deferred: importing the package must not load SUMO

    return libsumo


class SumoSimulator:
    """Starts trials in libsumo (one at a time in this process)."""

    def start(self, setup: TrialSetup) -> "SumoSimulation":
        return SumoSimulation(setup)


class SumoSimulation:
    """One trial running in libsumo."""

    def __init__(self, setup: TrialSetup):
        self._ls = _libsumo()
        self._setup = setup
        self._step = 0
        self._C = self._ls._libsumo  # the compiled functions under libsumo's Python wrappers
        self._const: dict[str, tuple[float, float, float, str]] = {}
        """Vehicle id -> ``(length_m, width_m, half_length_m, vclass)``."""
        self._pending_obstacles = {o.vehicle_id: o for o in setup.obstacles}
        self._profiles: dict[str, tuple[tuple[float, ...], int]] = {}
        fd, self._error_log = tempfile.mkstemp(prefix="lavqa_sumo_", suffix=".log")
        os.close(fd)
        self._ssm_dir: str | None = tempfile.mkdtemp(prefix="lavqa_sumo_ssm_") if setup.ssm else None
        self._ssm_result = SSMResult()
        self._t0_s = 0.0
        options = setup_options(setup)
        self.warmup_state = ""
        """How the warm-up was made with a cache: ``loaded`` (from its saved state), ``saved`` (made by
        :func:`make_warmup_state` for this run, then loaded), ``inexact: <why>`` (stepped here, no state:
        :func:`_inexact_state`); "" without a cache."""
        state_file = None
        if setup.warmup_s > 0 and setup.warmup_cache is not None:
            cache = Path(setup.warmup_cache)
            key = warmup_state_key(setup, options)
            state_file, inexact_mark = cache / f"{key}.xml.gz", cache / f"{key}.inexact"
            made = ""
            if not state_file.is_file() and not inexact_mark.is_file():
                made = "saved"
                make_warmup_state(["sumo", *options], float(setup.warmup_s), state_file)
            if state_file.is_file():
                self.warmup_state = made or "loaded"
            else:
                self.warmup_state = "inexact: " + inexact_mark.read_text(encoding="utf-8").strip()
                state_file = None
        args = [
            "sumo",
            *options,
            *(["--load-state", str(state_file)] if state_file is not None else []),
            "--error-log",
            self._error_log,
            *(setup.ssm_settings.options(EGO_ID, self._ssm_file) if self._ssm_dir is not None else []),
        ]
        self._guard(self._ls.start, args)
        self._running = True
        self._ours = {setup.ego.vehicle_id, *(o.vehicle_id for o in setup.obstacles)}
        try:
            t0 = 0.0
            if state_file is not None:  # the warm-up's saved state, loaded by --load-state
                t0 = float(self._ls.simulation.getTime())
            elif setup.warmup_s > 0:  # the demand fills the network first; step 0 is the ego's insertion
                self._guard(self._ls.simulationStep, float(setup.warmup_s))
                t0 = float(self._ls.simulation.getTime())
            for lane, speed in setup.lane_speeds_mps:
                self._guard(self._ls.lane.setMaxSpeed, lane, float(speed))
            for spawn in (setup.ego, *setup.obstacles):
                route_id = f"route_{spawn.vehicle_id}"
                self._guard(self._ls.route.add, route_id, list(spawn.edges))
                self._guard(
                    self._ls.vehicle.add,
                    spawn.vehicle_id,
                    route_id,
                    typeID=spawn.type_id,
                    depart=f"{t0 + spawn.depart_time_s:.6f}",
                    departLane=spawn.depart_lane,
                    departPos=f"{spawn.depart_pos_m:.6f}",
                    departSpeed=f"{spawn.depart_speed_mps:.6f}",
                )
            self._world = self._advance(first=True)
            # step 0's SUMO time: the SSM device stamps the step being computed, so its times are one step
            # before getTime() at the same world (checked against SUMO's collision step, tests/test_ssm.py)
            self._t0_s = float(self._ls.simulation.getTime()) - setup.step_s
            if self._world.ego is None:
                raise SimulationError(f"ego was not inserted at {setup.ego.edges[0]} pos {setup.ego.depart_pos_m:.2f}")
        except BaseException:
            self.close()
            raise

    # -- helpers ---------------------------------------------------------------------------------

    def _sumo_message(self) -> str:
        try:
            with open(self._error_log, encoding="utf-8", errors="replace") as fh:
                lines = [ln.strip() for ln in fh if ln.strip()]
        except OSError:
            return ""
        errors = [ln for ln in lines if ln.startswith("Error")]
        return (errors or lines or [""])[-1]

    def _error(self, exc: BaseException) -> SimulationError:
        """A libsumo exception as a :class:`SimulationError` with SUMO's own message."""
        detail = self._sumo_message()
        msg = str(exc)
        if detail and detail not in msg:
            msg = f"{msg}: {detail}"
        return SimulationError(f"SUMO: {msg}")

    def _guard(self, fn, *args, **kwargs):
        ls = self._ls
        try:
            return fn(*args, **kwargs)
        except (ls.TraCIException, ls.FatalTraCIError) as exc:
            raise self._error(exc) from None

    def _persons(self) -> tuple[VehicleState, ...]:
        """Every person in the network, as a road user of class ``pedestrian`` (SUMO's position is the
        person's front, like a vehicle's)."""
        p = self._ls.person
        out = []
        for pid in p.getIDList():
            length, width = p.getLength(pid), p.getWidth(pid)
            xf, yf = p.getPosition(pid)
            heading, x, y = _centre_pose(xf, yf, p.getAngle(pid), length)
            out.append(
                VehicleState(
                    pid,
                    x,
                    y,
                    heading,
                    p.getSpeed(pid),
                    length,
                    width,
                    p.getRoadID(pid),
                    0.0,
                    0.0,
                    "pedestrian",
                )
            )
        return tuple(out)

    def _constants(self, vid: str) -> tuple[float, float, float, str]:
        """``(length_m, width_m, half_length_m, vclass)`` of a vehicle, read from SUMO once (its type's)."""
        c = self._const.get(vid)
        if c is None:  # departed during the warm-up
            v = self._ls.vehicle
            length = v.getLength(vid)
            c = self._const[vid] = (length, v.getWidth(vid), 0.5 * length, v.getVehicleClass(vid))
        return c

    def _state(self, vid: str) -> VehicleState:
        """One vehicle's :class:`VehicleState` (:meth:`_advance` inlines the same reads and arithmetic)."""
        return self._states((vid,))[0]

    def _states(self, ids) -> list[VehicleState]:
        """The :class:`VehicleState` of each of ``ids``: libsumo's compiled getters called directly (not
        through its Python wrappers), the pose of :func:`_centre_pose` inlined, the named tuple made by
        ``tuple.__new__`` (the same tuple as its constructor's, without the Python frame). This runs for
        every road user every step."""
        C = self._C
        get_pos, get_angle, get_speed = C.vehicle_getPosition, C.vehicle_getAngle, C.vehicle_getSpeed
        get_road, get_lane_pos, get_dist = C.vehicle_getRoadID, C.vehicle_getLanePosition, C.vehicle_getDistance
        const, constants, new = self._const, self._constants, _tuple_new
        atan2, radians, sin, cos = _arctan2, _radians, _sin, _cos
        out = []
        for vid in ids:
            c = const.get(vid) or constants(vid)
            xf, yf = get_pos(vid, False)
            h = radians(90.0 - get_angle(vid))
            heading = atan2(sin(h), cos(h))
            half = c[2]
            out.append(
                new(
                    VehicleState,
                    (
                        vid,
                        xf - half * cos(heading),
                        yf - half * sin(heading),
                        heading,
                        get_speed(vid),
                        c[0],
                        c[1],
                        get_road(vid),
                        get_lane_pos(vid),
                        get_dist(vid),
                        c[3],
                    ),
                )
            )
        return out

    def _advance(self, first: bool = False) -> World:
        ls, C = self._ls, self._C
        try:
            C.simulation_step(0.0)  # libsumo's simulationStep without traci's step listeners (none here)
        except (ls.TraCIException, ls.FatalTraCIError) as exc:
            raise self._error(exc) from None
        if not first:
            self._step += 1
        departed = C.simulation_getDepartedIDList()
        if departed:
            self._departed(departed)
        if self._profiles:
            self._follow_profiles()
        ids = C.vehicle_getIDList()
        if EGO_ID in ids:
            states = self._states(ids)
            i = ids.index(EGO_ID)
            ego = states.pop(i)
        else:
            ego, states = None, self._states(ids)
        obstacles = tuple(states)
        if C.person_getIDCount():
            obstacles += self._persons()
        hits = C.simulation_getCollisions()
        collisions = (
            tuple(SumoCollision(self._step, c.collider, c.victim, c.type, c.lane) for c in hits) if hits else ()
        )
        return _tuple_new(World, (self._step, ego, obstacles, collisions))

    def _departed(self, departed) -> None:
        """The vehicles that departed this step: their sizes and classes kept; the ego's and the designated
        obstacles' speed and lane-change modes, and an obstacle's speed profile, set."""
        ls = self._ls
        for vid in departed:
            length = ls.vehicle.getLength(vid)
            self._const[vid] = (length, ls.vehicle.getWidth(vid), 0.5 * length, ls.vehicle.getVehicleClass(vid))
            if vid not in self._ours:
                continue  # background demand drives by SUMO's own models
            spawn = self._pending_obstacles.pop(vid, None)
            if spawn is not None and spawn.sumo_driven:  # SUMO's own models, its checks on, at most this fast
                ls.vehicle.setMaxSpeed(vid, spawn.depart_speed_mps)
                ls.vehicle.setLaneChangeMode(vid, LANE_CHANGE_MODE_TRACI_ONLY)
                continue
            ls.vehicle.setSpeedMode(
                vid, SPEED_MODE_IGNORE_ALL if (vid != EGO_ID or not self._setup.ego_autopilot) else SPEED_MODE_AUTOPILOT
            )
            strategic = vid == EGO_ID and self._setup.ego_autopilot and self._setup.ego_strategic_lane_changes
            ls.vehicle.setLaneChangeMode(vid, LANE_CHANGE_MODE_STRATEGIC if strategic else LANE_CHANGE_MODE_TRACI_ONLY)
            if spawn is not None:
                ls.vehicle.setSpeed(vid, spawn.depart_speed_mps)
                if spawn.speed_profile_mps:
                    self._profiles[vid] = (spawn.speed_profile_mps, self._step)

    def _follow_profiles(self) -> None:
        """Each profiled obstacle's speed after the next step (its driver model's)."""
        set_speed = self._C.vehicle_setSpeed
        for vid, (profile, inserted) in list(self._profiles.items()):
            i = self._step - inserted + 1  # the speed it is to have after the next step
            try:
                set_speed(vid, float(profile[min(i, len(profile) - 1)]))
            except Exception:  # it has left the network
                del self._profiles[vid]

    # -- the boundary ----------------------------------------------------------------------------

    def world(self) -> World:
        return self._world

    def command_ego(self, command: EgoCommand) -> None:
        if type(command) is PlaceEgo and not self._setup.ego_autopilot:  # every step of a trial: the short way
            x, y, heading, speed = command
            heading = float(heading)
            half = self._const[EGO_ID][2]
            C = self._C
            try:
                C.vehicle_moveToXY(
                    EGO_ID,
                    "",
                    -1,
                    float(x) + half * _cos(heading),
                    float(y) + half * _sin(heading),
                    (90.0 - math.degrees(heading)) % 360.0,  # _front_pose, inlined
                    KEEP_ROUTE_EXACT,
                )
                C.vehicle_setSpeed(EGO_ID, max(0.0, float(speed)))
            except (self._ls.TraCIException, self._ls.FatalTraCIError) as exc:
                raise self._error(exc) from None
            return
        v = self._ls.vehicle
        if isinstance(command, PlaceEgo):
            if self._setup.ego_autopilot:
                raise SimulationError("PlaceEgo is for a commanded ego, not the autopilot")
            xf, yf, angle = _front_pose(
                float(command.x_m), float(command.y_m), float(command.heading_rad), self._const[EGO_ID][0]
            )
            try:
                v.moveToXY(EGO_ID, "", -1, xf, yf, angle, KEEP_ROUTE_EXACT)
                v.setSpeed(EGO_ID, max(0.0, float(command.speed_mps)))
            except (self._ls.TraCIException, self._ls.FatalTraCIError) as exc:
                raise self._error(exc) from None
        elif isinstance(command, ChangeLane):
            if not self._setup.ego_autopilot:
                raise SimulationError("ChangeLane is for the autopilot")
            lane = v.getLaneIndex(EGO_ID) + command.lane_offset
            self._guard(v.changeLane, EGO_ID, lane, self._setup.lane_change_duration_s + 10.0)
        else:  # pragma: no cover - a programming error
            raise TypeError(f"unknown ego command {command!r}")

    def step(self) -> World:
        if not self._running:
            raise SimulationError("simulation is closed")
        self._world = self._advance()
        return self._world

    @property
    def _ssm_file(self) -> str:
        return os.path.join(self._ssm_dir or "", "ssm.xml")

    def close(self) -> None:
        if getattr(self, "_running", False):
            self._running = False
            try:
                self._ls.close()  # the SSM device writes its open conflicts here
            except (self._ls.TraCIException, self._ls.FatalTraCIError):
                pass
        try:
            os.unlink(self._error_log)
        except OSError:
            pass
        if getattr(self, "_ssm_dir", None) is not None:
            try:
                self._ssm_result = parse_ssm(self._ssm_file, EGO_ID, self._t0_s)
            finally:
                shutil.rmtree(self._ssm_dir or "", ignore_errors=True)
                self._ssm_dir = None

    def ssm(self) -> SSMResult:
        if getattr(self, "_running", False):
            raise SimulationError("the SSM result is read after close()")
        return self._ssm_result

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


_PROCESS_SIMULATOR: SumoSimulator | None = None


def process_simulator() -> SumoSimulator:
    """This process's simulator: the one place a :class:`SumoSimulator` is made (libsumo links one SUMO
    into the process, so every trial of a process goes through it)."""
    global _PROCESS_SIMULATOR
    if _PROCESS_SIMULATOR is None:
        _PROCESS_SIMULATOR = SumoSimulator()
    return _PROCESS_SIMULATOR


def raw_replay(setup: TrialSetup, ego_commands, compiled: bool = True) -> tuple[int, float]:
    """The floor under the boundary, for the benchmark: a trial's ``PlaceEgo`` commands (K, 4) replayed
    by calling libsumo directly, the same ``moveToXY``, ``setSpeed``, step, departures, per-vehicle reads,
    persons' count and collisions as :class:`SumoSimulation` makes each step, without its Python around
    them (the trial started and closed as usual, outside the timing). ``compiled``: libsumo's compiled
    functions (``libsumo._libsumo``, the fastest way into SUMO from Python, which the boundary calls);
    else its public Python API (``libsumo.vehicle.moveToXY``, ..., each a Python wrapper around the
    compiled function). Returns ``(steps, seconds of the stepping loop)``."""
    import time

    sim = process_simulator().start(setup)
    C = sim._C
    if compiled:
        move, set_speed, step = C.vehicle_moveToXY, C.vehicle_setSpeed, C.simulation_step
        departed, ids, persons, collisions = (
            C.simulation_getDepartedIDList,
            C.vehicle_getIDList,
            C.person_getIDCount,
            C.simulation_getCollisions,
        )
        position, angle_of, speed_of = C.vehicle_getPosition, C.vehicle_getAngle, C.vehicle_getSpeed
        road, lane_pos, distance = C.vehicle_getRoadID, C.vehicle_getLanePosition, C.vehicle_getDistance
    else:
        ls = sim._ls
        v = ls.vehicle
        move, set_speed, step = v.moveToXY, v.setSpeed, ls.simulation.step
        departed, ids = ls.simulation.getDepartedIDList, v.getIDList
        persons, collisions = ls.person.getIDCount, ls.simulation.getCollisions
        position, angle_of, speed_of = v.getPosition, v.getAngle, v.getSpeed
        road, lane_pos, distance = v.getRoadID, v.getLanePosition, v.getDistance
    length = sim._const[EGO_ID][0]
    profiles = list(sim._profiles.items())
    try:
        t0 = time.perf_counter()
        for k, (x, y, h, speed) in enumerate(ego_commands.tolist()):
            xf, yf, angle = _front_pose(x, y, h, length)
            move(EGO_ID, "", -1, xf, yf, angle, KEEP_ROUTE_EXACT)
            set_speed(EGO_ID, max(0.0, speed))
            step(0.0)
            departed()
            for vid, (profile, inserted) in profiles:  # the obstacle's driver model, as the boundary sets it
                if vid in ids():
                    set_speed(vid, profile[min(k + 2 - inserted, len(profile) - 1)])
            for vid in ids():
                position(vid, False), angle_of(vid), speed_of(vid)
                road(vid), lane_pos(vid), distance(vid)
            persons()
            collisions()
        elapsed = time.perf_counter() - t0
    finally:
        sim.close()
    return len(ego_commands), elapsed


if __name__ == "__main__":  # make_warmup_state's process: WARMUP_S PATH -- SUMO ARGS...
    import sys

    _make_warmup_state_here(sys.argv[4:], float(sys.argv[1]), Path(sys.argv[2]))
