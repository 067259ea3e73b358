"""Driving the console from a script: its process and address, and the headless Chromium to open it in
(the browser test, ``benchmarks/console_timing.py`` and ``docs/console_screenshot.py`` share these).

The browser is Debian's Chromium (``CHROMIUM``, else ``chromium`` on the PATH), never one a Python
package downloads; the flags keep it from reaching for the network this machine does not have.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

__all__ = ["CHROMIUM_ARGS", "chromium_path", "start_console"]

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_path() -> str | None:
    """Debian's Chromium: ``CHROMIUM``, else ``chromium`` (or ``chromium-browser``) on the PATH."""
    return os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


def start_console(*args: str, stderr=None) -> tuple[subprocess.Popen, str]:
    """``python -m lavqa_sumo.console --port 0 ARGS`` in a subprocess, and the address from its first line
    (``RuntimeError`` if it printed none: it refused its input or failed to start)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "lavqa_sumo.console", "--port", "0", *args],
        stdout=subprocess.PIPE,
        stderr=stderr,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    m = re.search(r"(http://[^ ]+/)", line)
    if not m:
        proc.wait(timeout=30)
        err = proc.stderr.read() if proc.stderr is not None else ""
        raise RuntimeError(f"the console printed no address: {line!r} {err}".strip())
    return proc, m.group(1)
