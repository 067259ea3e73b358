"""``python -m lavqa_sumo.console``: a person as the remote operator, in a browser.

A local web server (Starlette over uvicorn, with websockets) serves one page and runs the trials of a
scenario in real time in a simulation process of its own (:mod:`lavqa_sumo.console.runner`). The page
draws the scene as the operator sees it and, when the ego asks, the question with its answers as buttons
and keys; the person's answer takes effect at ``asked + network + response`` in simulation time
(:mod:`lavqa_sumo.decision.human`). The records are the sweep's (``trials.jsonl``, ``trials.csv``,
``summary.csv``), in ``--out``; running the same command again resumes the study where it stopped.
The server is :mod:`lavqa_sumo.console.server`.

Exit codes: 0 (stopped, or the study finished with ``--exit-when-done``), 2 bad input (one line).
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import sys
from pathlib import Path

from lavqa_sumo.console.server import PROG, bind, check_study_folder, open_session, serve
from lavqa_sumo.console.study import MODES, ConsoleConfig
from lavqa_sumo.core.config import FieldError, InputError, from_mapping, load_toml
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS

__all__ = ["main", "parser", "config_from_args"]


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


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    from lavqa_sumo.scenario.load import load_scenario

    try:
        config = config_from_args(args)
        scenario = load_scenario(config.scenario)
        out, fp = check_study_folder(config, scenario, args.fresh)
        sock = bind(config.host, config.port)
    except InputError as exc:
        print(f"{PROG}: error: {exc}".replace("\n", " "), file=sys.stderr)
        return 2
    session = open_session(config, scenario, out, fp, argv, args.fresh, args.exit_when_done)
    host, port = sock.getsockname()[:2]
    shown_host = f"[{host}]" if ":" in host else host
    left = len(session.remaining())
    address = (
        f"lavqa_sumo console: http://{shown_host}:{port}/  ({scenario.name}, {config.mode}, "
        f"{left} of {len(session.order)} trials to run, network {config.network.describe()}; records in {out}; "
        "Ctrl-C stops)"
    )
    try:
        asyncio.run(serve(session, sock, address))
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
        session.records.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
