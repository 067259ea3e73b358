"""The console's server: the study as it runs (:class:`Session`: the order, the records, the simulation
process and the page), the Starlette application serving the page and its WebSocket, and the folder a
study keeps its records in (``python -m lavqa_sumo.console`` starts it).

Why Starlette: the page needs one static route and one WebSocket, no request schemas; Starlette is the
ASGI toolkit FastAPI is built on, small and well kept, and uvicorn with the ``websockets`` library is the
reference ASGI server for it. The page (``static/index.html``) is plain HTML and JavaScript, no build
step, shipped inside the package.

The page and the server each keep their own clock. The page timestamps the moment a question is painted
and the key press with ``performance.timeOrigin + performance.now()``; the response time is their
difference on the page's clock alone. The offset between the clocks is estimated by the page (five
pings, the one of least round trip: offset = server time - midpoint) and recorded with every answer,
together with the display lag (the question's paint time on the server's clock minus the moment the
simulation sent it).
"""

from __future__ import annotations

import asyncio
import json
import math
import multiprocessing as mp
import queue as queue_mod
import socket
import sys
import threading
import time
from importlib import resources
from pathlib import Path

from lavqa_sumo.console.runner import RunRequest, runner_main
from lavqa_sumo.console.study import ConsoleConfig, run_key, study_order, write_config, write_tables
from lavqa_sumo.core.config import InputError
from lavqa_sumo.decision.human import HumanAnswer

__all__ = ["RUN_FILE", "Session", "make_app", "bind", "check_study_folder", "open_session", "serve"]

PROG = "python -m lavqa_sumo.console"
"""The command, in the messages on stderr."""
RUN_FILE = "console.json"
"""The study's fingerprint in ``--out``: a rerun with other settings is refused."""


def bind(host: str, port: int) -> socket.socket:
    """A listening, non-blocking socket on ``host:port`` (an ``InputError`` naming ``--port`` if it cannot)."""
    try:
        sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except OSError as exc:
        raise InputError(f"--port: cannot listen on {host}:{port}: {exc.strerror}") from None
    sock.listen(16)
    sock.setblocking(False)
    return sock


class Session:
    """The study as the server runs it: the order, the records, the simulation process and the page.

    States: ``waiting`` (for the person to start), ``running``, ``between`` (the break before the next
    trial), ``paused`` and ``finished``. A closed page in the middle of a trial interrupts it: it is not
    recorded and runs again when the person resumes.
    """

    def __init__(self, config: ConsoleConfig, scenario, out: Path, records, argv=(), exit_when_done=False):
        self.config, self.scenario, self.out, self.records = config, scenario, out, records
        self.order = study_order(config)
        self.exit_when_done = exit_when_done
        self.done = {key for _, key, _ in records.scan()}
        self.state = "waiting"
        self.pause_requested = False
        self.page = None
        self.current: int | None = None
        self.clock = {"offset_ms": math.nan, "rtt_ms": math.nan}
        self.emitted_ms: dict[int, float] = {}
        self.countdown: asyncio.Task | None = None
        self.summary_rows: list[dict] = []
        self.runner_error = ""
        self.stop_event: asyncio.Event | None = None
        ctx = mp.get_context("spawn")
        self.commands = ctx.Queue()
        self.events = ctx.Queue()
        self.process = ctx.Process(
            target=runner_main, args=(str(scenario.source), self.commands, self.events), daemon=True
        )
        self.loop: asyncio.AbstractEventLoop | None = None

    # ---- the simulation process
    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.stop_event = asyncio.Event()
        self.process.start()
        threading.Thread(target=self._pump, name="runner-events", daemon=True).start()

    def _pump(self) -> None:
        """The runner's events into the event loop (a thread: the queue blocks)."""
        assert self.loop is not None
        while True:
            try:
                event = self.events.get(timeout=0.5)
            except queue_mod.Empty:
                if not self.process.is_alive():
                    event = ("died", f"the simulation process ended (exit code {self.process.exitcode})")
                else:
                    continue
            except (EOFError, OSError):
                return
            asyncio.run_coroutine_threadsafe(self.on_runner(*event), self.loop)
            if event[0] == "died":
                return

    def close(self) -> None:
        try:
            self.commands.put(("stop", None))
        except (OSError, ValueError):
            pass
        self.process.join(timeout=3)
        if self.process.is_alive():
            self.process.terminate()

    # ---- the page
    async def send(self, msg: dict) -> None:
        page = self.page
        if page is None:
            return
        try:
            await page.send_text(json.dumps(_jsonable(msg), separators=(",", ":"), allow_nan=False))
        except Exception:  # the page went away; its disconnect is handled by its own handler
            pass

    async def set_state(self, state: str, text: str) -> None:
        self.state = state
        await self.send({"type": "state", "state": state, "text": text})

    def remaining(self) -> list[int]:
        return [
            i for i, (t, m) in enumerate(self.order) if run_key(self.scenario.name, m, t, self.config) not in self.done
        ]

    async def connect(self, page) -> None:
        old, self.page = self.page, page
        if old is not None:
            try:
                await old.close(code=4000, reason="another page took over")
            except Exception:
                pass
        c = self.config
        await self.send(
            {
                "type": "hello",
                "scenario": self.scenario.name,
                "mode": c.mode,
                "trials": len(self.order),
                "out": str(self.out),
                "network": c.network.describe() + " round trip, half before the question, half after the answer",
                "slowdown": c.slowdown,
                "server_time_ms": time.time() * 1000.0,
            }
        )
        left = self.remaining()
        if self.runner_error:
            await self.send({"type": "error", "text": self.runner_error})
        if not left:
            await self.finish()
        elif self.state == "running":
            await self.send({"type": "state", "state": "running", "text": "trial in progress"})
        else:
            done = len(self.order) - len(left)
            if self.state == "paused" or done:
                what = f"{done} of {len(self.order)} trials already recorded; " if done else ""
                await self.set_state("paused", f"{what}press Space to resume")
            else:
                await self.set_state("waiting", "press Space to start")

    async def disconnect(self, page) -> None:
        if page is not self.page:
            return
        self.page = None
        if self.state == "running":
            self.commands.put(("abort", "the page was closed"))
        if self.countdown is not None:
            self.countdown.cancel()
        if self.state in ("between", "waiting"):
            self.state = "paused"

    async def on_page(self, msg: dict) -> None:
        kind = msg.get("type")
        if kind == "ping":
            await self.send(
                {
                    "type": "pong",
                    "id": msg.get("id"),
                    "t_page_ms": msg.get("t_page_ms"),
                    "t_server_ms": time.time() * 1e3,
                }
            )
        elif kind == "clock":
            self.clock = {"offset_ms": _num(msg.get("offset_ms")), "rtt_ms": _num(msg.get("rtt_ms"))}
        elif kind == "start":
            if self.state in ("waiting", "paused", "between"):
                self.pause_requested = False
                if self.countdown is not None:
                    self.countdown.cancel()
                await self.start_next()
        elif kind == "pause":
            if self.state == "running":
                self.pause_requested = True
                await self.send({"type": "state", "state": "running", "text": "pausing after this trial"})
            elif self.state == "between":
                if self.countdown is not None:
                    self.countdown.cancel()
                await self.set_state("paused", "paused: press Space to resume")
        elif kind == "answer" and self.state == "running":
            qid = int(msg.get("id", -1))
            shown, key = _num(msg.get("t_shown_page_ms")), _num(msg.get("t_key_page_ms"))
            response_ms = key - shown
            if not (math.isfinite(response_ms) and response_ms >= 0):
                return  # not an answer the page could have measured
            offset = self.clock["offset_ms"]
            extra = {
                "via": str(msg.get("via", ""))[:10],
                "clock_offset_ms": round(offset, 3),
                "clock_rtt_ms": round(self.clock["rtt_ms"], 3),
            }
            if qid in self.emitted_ms and math.isfinite(offset):
                extra["display_lag_ms"] = round(shown + offset - self.emitted_ms[qid], 3)
            text = str(msg.get("answer", ""))[:200]
            self.commands.put(("answer", HumanAnswer(qid, text, response_ms / 1000.0, extra)))

    # ---- the trials
    async def start_next(self) -> None:
        left = self.remaining()
        if not left:
            await self.finish()
            return
        if self.page is None:
            self.state = "paused"
            return
        i = left[0]
        trial, method = self.order[i]
        from lavqa_sumo.study.trial import trial_seed

        responses = tuple(
            float(v)
            for _, _, rows in self.records.scan()
            for r in rows
            for v in str(r.get("question_response_ms", "")).split(";")
            if v not in ("", "nan")
        )
        self.current = i
        self.emitted_ms.clear()
        self.state = "running"
        await self.send({"type": "state", "state": "running", "text": f"trial {i + 1} of {len(self.order)}"})
        self.commands.put(
            (
                "run",
                RunRequest(
                    position=i + 1,
                    of=len(self.order),
                    trial=trial,
                    seed=trial_seed(self.config.seed, self.scenario.name, trial),
                    method=method,
                    network=self.config.network,
                    slowdown=self.config.slowdown,
                    responses_ms=responses,
                    clock_offset_ms=self.clock["offset_ms"],
                    clock_rtt_ms=self.clock["rtt_ms"],
                    licom=self.config.licom,
                ),
            )
        )

    async def on_runner(self, kind: str, payload) -> None:
        if kind == "message":
            if payload.get("type") == "question":
                self.emitted_ms[payload["id"]] = payload.pop("emitted_ms")
            await self.send(payload)
        elif kind == "row":
            await self.record(payload)
        elif kind == "aborted":
            self.current = None
            if self.state == "running":
                await self.set_state("paused", f"trial interrupted ({payload}); it runs again when you resume")
        elif kind in ("failed", "died"):
            self.runner_error = str(payload)
            print(f"{PROG}: {payload}", file=sys.stderr)
            await self.send({"type": "error", "text": str(payload)})
            self.current = None
            if kind == "died" or self.state == "running":
                await self.set_state("paused", "the simulation failed: see the server's output")
            if kind == "died" and self.stop_event is not None:
                self.stop_event.set()

    async def record(self, row: dict) -> None:
        i = self.current
        assert i is not None
        trial, method = self.order[i]
        key = run_key(self.scenario.name, method, trial, self.config)
        self.records.append(key, [row])
        self.done.add(key)
        self.current = None
        self.summary_rows = write_tables(self.out, self.records, self.scenario.name, self.config)
        left = self.remaining()
        outcome = {k: row.get(k) for k in ("collided", "completed", "time_to_complete_s", "questions", "answered")}
        next_in = None if not left else self.config.break_s
        await self.send(
            {"type": "trial_end", "index": i + 1, "of": len(self.order), "outcome": outcome, "next_in_s": next_in}
        )
        if not left:
            await self.finish()
        elif self.pause_requested:
            self.pause_requested = False
            await self.set_state("paused", "paused: press Space to resume")
        else:
            await self.set_state("between", "trial recorded; P pauses before the next one")
            self.countdown = asyncio.create_task(self._next_after(self.config.break_s))

    async def _next_after(self, seconds: float) -> None:
        try:
            await asyncio.sleep(seconds)
        except asyncio.CancelledError:
            return
        if self.state == "between":
            await self.start_next()

    async def finish(self) -> None:
        if not self.summary_rows:
            self.summary_rows = write_tables(self.out, self.records, self.scenario.name, self.config)
        await self.set_state("finished", f"study finished: {len(self.order)} trials recorded in {self.out}")
        await self.send({"type": "summary", "rows": self.summary_rows, "out": str(self.out)})
        if self.exit_when_done and self.stop_event is not None:
            self.stop_event.set()


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _jsonable(v):
    """JSON for the page: NaN and infinities as null, numpy scalars as numbers."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def make_app(session: Session):
    """The Starlette application: ``/`` the page, ``/ws`` its WebSocket."""
    from starlette.applications import Starlette
    from starlette.responses import HTMLResponse
    from starlette.routing import Route, WebSocketRoute
    from starlette.websockets import WebSocketDisconnect

    page_html = resources.files("lavqa_sumo.console").joinpath("static/index.html").read_text(encoding="utf-8")

    async def index(request):
        return HTMLResponse(page_html, headers={"Cache-Control": "no-store"})

    async def ws(websocket):
        await websocket.accept()
        await session.connect(websocket)
        try:
            while True:
                text = await websocket.receive_text()
                try:
                    msg = json.loads(text)
                except ValueError:
                    continue
                if isinstance(msg, dict):
                    await session.on_page(msg)
        except WebSocketDisconnect:
            pass
        finally:
            await session.disconnect(websocket)

    return Starlette(routes=[Route("/", index), WebSocketRoute("/ws", ws)])


async def serve(session: Session, sock: socket.socket, address: str) -> None:
    """Serve ``session``'s page on ``sock`` until the session stops (or Ctrl-C); ``address`` is printed once
    the server listens."""
    import uvicorn

    loop = asyncio.get_running_loop()
    session.start(loop)
    server = uvicorn.Server(
        uvicorn.Config(make_app(session), log_level="warning", lifespan="off", ws="websockets-sansio")
    )
    serving = asyncio.create_task(server.serve(sockets=[sock]))
    while not server.started and not serving.done():
        await asyncio.sleep(0.02)
    print(address, flush=True)
    assert session.stop_event is not None
    stopper = asyncio.create_task(session.stop_event.wait())
    await asyncio.wait({serving, stopper}, return_when=asyncio.FIRST_COMPLETED)
    if not serving.done():
        server.should_exit = True
        await serving


def check_study_folder(config: ConsoleConfig, scenario, fresh: bool) -> tuple[Path, dict]:
    """``config.out`` and the study's fingerprint; an ``InputError`` if ``--out`` is not a folder or holds a
    console study with other settings (unless ``fresh``)."""
    from lavqa_sumo.study.records import _file_digest

    out = Path(config.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: --out exists and is not a folder")
    digest = "|".join(_file_digest(p) for p in (scenario.source, scenario.network, scenario.routes))
    fp = config.fingerprint(digest)
    run_file = out / RUN_FILE
    if run_file.exists() and not fresh:
        try:
            old = json.loads(run_file.read_text(encoding="utf-8")).get("fingerprint")
        except (OSError, ValueError):
            old = None
        if old != fp:
            raise InputError(
                f"{out}: holds a console study with other settings; rerun with --fresh to discard its "
                f"trials, or choose another --out"
            )
    return out, fp


def open_session(
    config: ConsoleConfig, scenario, out: Path, fingerprint: dict, argv, fresh: bool, exit_when_done: bool
) -> Session:
    """The study's records in ``out`` (discarded first with ``fresh``), its fingerprint and configuration
    written, and its :class:`Session`."""
    from lavqa_sumo.core.files import atomic_write_text
    from lavqa_sumo.scenario.load import scenario_summary
    from lavqa_sumo.study.records import TrialRecords

    out.mkdir(parents=True, exist_ok=True)
    records = TrialRecords(out)
    if fresh:
        records.remove()
    atomic_write_text(out / RUN_FILE, json.dumps({"fingerprint": fingerprint}, indent=1) + "\n")
    write_config(out, config, scenario_summary(scenario), study_order(config), argv)
    return Session(config, scenario, out, records, argv, exit_when_done=exit_when_done)
