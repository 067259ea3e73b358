"""``python -m lavqa_sumo.console``: a person as the remote operator, in a browser.

A local web server (Starlette over uvicorn, with websockets) serves one page and runs the trials of a
scenario in real time in a simulation process of its own (:mod:`lavqa_sumo.console.runner`). The page
draws the scene as the operator sees it and, when the ego asks, the question with its answers as buttons
and keys; the person's answer takes effect at ``asked + network + response`` in simulation time
(:mod:`lavqa_sumo.decision.human`). The records are the sweep's (``trials.jsonl``, ``trials.csv``,
``summary.csv``), in ``--out``; running the same command again resumes the study where it stopped.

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

Exit codes: 0 (stopped, or the study finished with ``--exit-when-done``), 2 bad input (one line).
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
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
from lavqa_sumo.console.study import (
    MODES,
    ConsoleConfig,
    run_key,
    study_order,
    write_config,
    write_tables,
)
from lavqa_sumo.core.config import FieldError, InputError, from_mapping, load_toml
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS
from lavqa_sumo.decision.human import HumanAnswer

__all__ = ["main", "parser", "config_from_args", "Session", "make_app"]

PROG = "python -m lavqa_sumo.console"
RUN_FILE = "console.json"


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    d = ConsoleConfig()
    p = _Parser(
        prog=PROG,
        description="A person as the remote operator: trials of a scenario in real time in the browser, the "
        "questions answered by keys or buttons, the latency injected and the response measured.",
    )
    p.add_argument("--config", metavar="TOML", help="settings file (table [console], keys as the flags)")
    p.add_argument(
        "--scenario",
        metavar="NAME_OR_FILE",
        help=f"built-in scenario ({', '.join(BUILTIN_SCENARIOS)}) or scenario file (default: {d.scenario})",
    )
    p.add_argument("--mode", choices=MODES, help=f"the view, or a study of both (default: {d.mode})")
    p.add_argument("--trials", type=int, help=f"trials to run (study: even, half per view; default: {d.trials})")
    p.add_argument("--seed", type=int, help=f"base seed, as the sweep's (default: {d.seed})")
    p.add_argument(
        "--network-ms", type=float, help=f"injected network delay, round trip (default: {d.network_ms:g} ms)"
    )
    p.add_argument(
        "--network-kind",
        choices=("fixed", "lognormal"),
        help="fixed, or drawn per question (lognormal with median --network-ms; default: fixed)",
    )
    p.add_argument("--network-sigma", type=float, help="lognormal: sd of the log delay")
    p.add_argument("--lavqa-quantile", type=float, help="LAVQA shifts by this quantile of the network delay")
    p.add_argument(
        "--licom",
        choices=("tau", "expected"),
        help="the LAVQA view's map: at t + tau (default), or expected over the network delay's distribution",
    )
    p.add_argument("--slowdown", type=float, help="wall seconds per simulated second (default: 1, real time)")
    p.add_argument("--break-s", type=float, help=f"pause between trials (default: {d.break_s:g} s)")
    p.add_argument("--host", help=f"address to listen on (default: {d.host})")
    p.add_argument("--port", type=int, help=f"port (default: {d.port}; 0: any free port)")
    p.add_argument("--out", metavar="DIR", help=f"output folder (default: {d.out})")
    p.add_argument("--fresh", action="store_true", help="discard the records of another study in --out")
    p.add_argument("--exit-when-done", action="store_true", help="stop the server when the last trial is recorded")
    return p


_FLAGS = (
    "scenario",
    "mode",
    "trials",
    "seed",
    "network_ms",
    "network_kind",
    "network_sigma",
    "lavqa_quantile",
    "licom",
    "slowdown",
    "break_s",
    "host",
    "port",
    "out",
)


def config_from_args(args) -> ConsoleConfig:
    """The settings file overridden by the flags; bad input is an InputError naming file or flag."""
    base: dict = {}
    if args.config:
        raw = load_toml(Path(args.config))
        unknown = sorted(set(raw) - {"console"})
        if unknown:
            raise InputError(f"{args.config}: {unknown[0]}: unknown table (expected [console])")
        base = dict(raw.get("console", {}))
        if isinstance(base.get("scenario"), str) and base["scenario"] not in BUILTIN_SCENARIOS:
            base["scenario"] = str(Path(args.config).parent / base["scenario"])
    cfg = from_mapping(ConsoleConfig, base, source=args.config or "defaults", prefix="console")
    over = {k: getattr(args, k) for k in _FLAGS if getattr(args, k) is not None}
    try:
        return dataclasses.replace(cfg, **over)
    except FieldError as exc:
        raise InputError(f"--{exc.key.replace('_', '-')}: {exc.problem}") from None


def _bind(host: str, port: int) -> socket.socket:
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


async def _serve(session: Session, sock: socket.socket, address: str) -> None:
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


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    from lavqa_sumo.scenario.load import load_scenario, scenario_summary
    from lavqa_sumo.study.records import TrialRecords, _file_digest

    try:
        config = config_from_args(args)
        scenario = load_scenario(config.scenario)
        out = Path(config.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: --out exists and is not a folder")
        digest = "|".join(_file_digest(p) for p in (scenario.source, scenario.network, scenario.routes))
        fp = config.fingerprint(digest)
        run_file = out / RUN_FILE
        if run_file.exists() and not args.fresh:
            try:
                old = json.loads(run_file.read_text(encoding="utf-8")).get("fingerprint")
            except (OSError, ValueError):
                old = None
            if old != fp:
                raise InputError(
                    f"{out}: holds a console study with other settings; rerun with --fresh to discard its "
                    f"trials, or choose another --out"
                )
        sock = _bind(config.host, config.port)
    except InputError as exc:
        print(f"{PROG}: error: {exc}".replace("\n", " "), file=sys.stderr)
        return 2
    from lavqa_sumo.core.files import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    records = TrialRecords(out)
    if args.fresh:
        records.remove()
    atomic_write_text(run_file, json.dumps({"fingerprint": fp}, indent=1) + "\n")
    order = study_order(config)
    write_config(out, config, scenario_summary(scenario), order, argv)
    session = Session(config, scenario, out, records, argv, exit_when_done=args.exit_when_done)
    host, port = sock.getsockname()[:2]
    shown_host = f"[{host}]" if ":" in host else host
    left = len(session.remaining())
    address = (
        f"lavqa_sumo console: http://{shown_host}:{port}/  ({scenario.name}, {config.mode}, "
        f"{left} of {len(order)} trials to run, network {config.network.describe()}; records in {out}; Ctrl-C stops)"
    )
    try:
        asyncio.run(_serve(session, sock, address))
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
        records.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
