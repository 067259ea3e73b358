"""A sweep's finished trials on disk, append-only, and the configuration they belong to (at the edge).

``trials.jsonl`` in the sweep's ``--out``: one line per finished trial, ``{"key": ..., "rows": [...]}``,
written and flushed to the operating system the moment the trial finishes (no fsync: a killed process
loses nothing the OS has; a power cut may lose the last records). A line is only ever appended, never
rewritten, so a kill at any moment (``kill -9``, a crash) can at worst leave the last line torn; a torn or
unreadable last line is dropped (and cut off the file) when the records are read again, and that trial
simply runs again. Keys are deterministic (:func:`task_key`), so a rerun of the same command finds what
is done and runs only the rest; a key met twice keeps its first record.

``run.json`` holds the configuration's *fingerprint* (:func:`fingerprint`): everything that decides
the numbers (the sweep's settings except how it is run, the scenario, network and route files'
contents, the package version). A rerun into the same ``--out`` with a different fingerprint is
refused with what differs (:func:`differences`), unless the user asks for a fresh run.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import BinaryIO, Iterator

from lavqa_sumo.core.files import atomic_write_text

__all__ = ["TrialRecords", "restore_row", "task_key", "fingerprint", "differences", "RECORDS_FILE", "RUN_FILE"]

RECORDS_FILE = "trials.jsonl"
RUN_FILE = "run.json"


def task_key(scenario: str, method: str, trial: int, latencies_ms) -> str:
    """The deterministic key of a trial run: ``scenario|method|trial|latency,latency,...``."""
    return f"{scenario}|{method}|{int(trial)}|{','.join(f'{float(v):g}' for v in latencies_ms)}"


def restore_row(row: dict) -> dict:
    """A row as read back from ``trials.jsonl``: JSON's nulls (NaN, or a None, when written) as NaN."""
    return {k: (math.nan if v is None else v) for k, v in row.items()}


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else v
    if hasattr(v, "item"):  # numpy scalars
        return v.item()
    return v


class TrialRecords:
    """The append-only ``trials.jsonl`` of a sweep's output folder."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / RECORDS_FILE
        self._file: BinaryIO | None = None

    def scan(self) -> Iterator[tuple[int, str, list[dict]]]:
        """Every readable record, in file order, as ``(offset, key, rows)`` (``offset``: where its line
        starts, for :meth:`read_at`; ``rows`` with JSON's nulls as NaN), read line by line (memory: one
        line). A torn or unreadable line ends the scan and is cut off the file with everything after it.
        Keys met twice are all yielded (the first one counts)."""
        if not self.path.is_file():
            return
        good_end = 0
        with open(self.path, "rb") as f:
            while True:
                line = f.readline()
                if not line:
                    break
                if not line.endswith(b"\n"):
                    break  # a torn last line (no newline): the write was cut
                try:
                    rec = json.loads(line)
                    key, rows = rec["key"], rec["rows"]
                    rows = [restore_row(r) for r in rows]
                except (ValueError, KeyError, TypeError, AttributeError):
                    break  # unreadable: everything from here on is dropped
                yield good_end, key, rows
                good_end += len(line)
            torn = f.tell() != good_end  # stopped at a torn or unreadable line
        if torn:
            with open(self.path, "r+b") as f:
                f.truncate(good_end)

    def read_at(self, handle: BinaryIO, offset: int) -> tuple[str, list[dict]]:
        """The record whose line starts at ``offset`` (from :meth:`scan`) of the open file ``handle``."""
        handle.seek(offset)
        rec = json.loads(handle.readline())
        return rec["key"], [restore_row(r) for r in rec["rows"]]

    def load(self) -> dict[str, list[dict]]:
        """Finished trials by key (the first record of a key); a torn last line is dropped and cut off
        the file. Holds every record: :meth:`scan` reads them one at a time."""
        done: dict[str, list[dict]] = {}
        for _, key, rows in self.scan():
            done.setdefault(key, rows)
        return done

    def append(self, key: str, rows: list[dict]) -> None:
        """Write one finished trial (a single line, flushed to the OS at once)."""
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "ab")
        line = json.dumps(
            {"key": key, "rows": [{k: _jsonable(v) for k, v in r.items()} for r in rows]},
            separators=(",", ":"),
            allow_nan=True,
        )
        self._file.write(line.encode("utf-8") + b"\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def remove(self) -> None:
        self.close()
        if self.path.exists():
            self.path.unlink()


def _file_digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def fingerprint(config_dict: dict, scenarios, version: str) -> dict:
    """What decides a sweep's numbers, as a flat ``{dotted key: value}`` dict (JSON types)."""
    flat: dict = {"package_version": version}

    def walk(prefix, value):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        elif isinstance(value, (list, tuple)):
            flat[prefix] = [_jsonable(v) for v in value]
        else:
            flat[prefix] = _jsonable(value)

    walk("sweep", {k: v for k, v in config_dict.items() if k not in ("workers", "out", "trial_timeout_s")})
    for sc in scenarios:
        flat[f"scenario.{sc.name}.file"] = _file_digest(sc.source)
        flat[f"scenario.{sc.name}.network"] = _file_digest(sc.network)
        flat[f"scenario.{sc.name}.routes"] = _file_digest(sc.routes)
    return flat


def differences(old: dict, new: dict, most: int = 4) -> list[str]:
    """``key: old -> new`` for the keys whose values differ (at most ``most``, then a count)."""
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k, "(absent)"), new.get(k, "(absent)")
        if a != b:
            if k.startswith("scenario.") and "(absent)" not in (a, b):  # digests: say which file, not the hashes
                out.append(f"{k} changed (file contents)")
            else:
                out.append(f"{k}: {a} -> {b}")
    if len(out) > most:
        out = out[:most] + [f"and {len(out) - most} more"]
    return out


def read_run(folder: Path) -> dict | None:
    path = Path(folder) / RUN_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())["fingerprint"]
    except (ValueError, KeyError, TypeError):
        return None


def write_run(folder: Path, fp: dict) -> None:
    atomic_write_text(Path(folder) / RUN_FILE, json.dumps({"fingerprint": fp}, indent=1) + "\n")
