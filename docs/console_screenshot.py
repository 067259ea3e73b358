"""The console's screenshot in docs/console.md: ``python docs/console_screenshot.py`` (writes docs/console.png).

Starts ``python -m lavqa_sumo.console --scenario right_turn --mode lavqa`` into a scratch folder, opens
it in Debian's headless Chromium (Playwright, ``CHROMIUM`` or ``chromium`` on the PATH), starts the
trials and answers "turn" to every question until one is on screen while the LICP at t + tau is at least
``--min-licp``; then takes the screenshot. Needs the test extra (``pip install -e ".[test]"``).
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(Path(__file__).with_name("console.png")))
    p.add_argument("--min-licp", type=float, default=0.2)
    p.add_argument("--trials", type=int, default=8)
    args = p.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from lavqa_sumo.console.drive import CHROMIUM_ARGS, chromium_path, start_console

    chromium = chromium_path()
    if not chromium:
        print("console_screenshot: no chromium (apt-get install chromium)", file=sys.stderr)
        return 2
    scratch = tempfile.mkdtemp(prefix="lavqa_console_")
    cmd = ["--scenario", "right_turn", "--mode", "lavqa", "--trials", str(args.trials), "--out", scratch]
    console, url = start_console(*cmd, "--break-s", "0")
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url)
            page.wait_for_function("window.consoleState && window.consoleState.connected")
            page.keyboard.press("Space")
            deadline = time.time() + 60 * args.trials
            while time.time() < deadline:
                page.wait_for_function("document.getElementById('question').dataset.state === 'open'", timeout=60_000)
                page.wait_for_timeout(400)
                licp = re.findall(r"\d+\.\d+", page.inner_text("#licp"))
                if licp and float(licp[-1]) >= args.min_licp:
                    page.screenshot(path=args.out)
                    print(f"wrote {args.out} (LICP {licp[-1]})")
                    return 0
                page.keyboard.press("1")
            print("console_screenshot: no question with that LICP in time", file=sys.stderr)
            return 1
    finally:
        console.terminate()
        console.wait(timeout=20)
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
