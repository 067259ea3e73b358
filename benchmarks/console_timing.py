"""How exact the console is as an instrument: ``python benchmarks/console_timing.py [--trials 3]``.

Runs ``python -m lavqa_sumo.console`` (right turn, LAVQA view) in headless Chromium through Playwright,
answering every question by key ``--wait-ms`` after it is on screen ("yield" for the first question of a
trial, "turn" after), then reads the records and prints, over every answered question:

* the effect-time error: ``effect_s - (asked_s + network + response)`` (the rounding to 0.01 s steps);
* the measured response against the script's own wait (what the page adds: key dispatch, paint);
* the display lag (the question's paint on the server's clock minus the moment the simulation sent it);
* the clock offset estimate (one machine: the truth is 0) and its round trip;
* the pacing: the worst lag of a step behind real time, and the steps run more than one step late;
* late answers.

Needs the test extra and Debian's chromium (``CHROMIUM`` or ``chromium`` on the PATH).
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import statistics
import sys
import tempfile
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--network-ms", type=float, default=300.0)
    p.add_argument("--wait-ms", type=float, default=600.0)
    args = p.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from lavqa_sumo.console.drive import CHROMIUM_ARGS, chromium_path, start_console

    chromium = chromium_path()
    if not chromium:
        print("console_timing: no chromium (apt-get install chromium)", file=sys.stderr)
        return 2
    out = Path(tempfile.mkdtemp(prefix="lavqa_console_timing_"))
    cmd = ["--scenario", "right_turn", "--mode", "lavqa", "--trials", str(args.trials)]
    cmd += ["--network-ms", f"{args.network_ms:g}", "--out", str(out), "--break-s", "0", "--exit-when-done"]
    console, url = start_console(*cmd)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url)
            page.wait_for_function("window.consoleState && window.consoleState.connected")
            page.keyboard.press("Space")
            last, trial_of_last = 0, None
            while console.poll() is None:
                try:
                    page.wait_for_function(
                        "document.getElementById('question').dataset.state === 'open'", timeout=2_000
                    )
                except Exception:
                    continue
                qid = int(page.get_attribute("#question", "data-question-id"))
                trial = page.inner_text("#trial-no")
                if qid == last and trial == trial_of_last:
                    continue
                page.wait_for_timeout(args.wait_ms)
                page.keyboard.press("2" if qid == 1 else "1")
                last, trial_of_last = qid, trial
            browser.close()
        with open(out / "trials.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    finally:
        if console.poll() is None:
            console.terminate()
        console.wait(timeout=30)
    errors, extra, lags, offsets, rtts = [], [], [], [], []
    for r in rows:
        for e in json.loads(r["question_log"]):
            if "response_ms" not in e:
                continue
            errors.append(e["effect_s"] - e["asked_s"] - (e["network_ms"] + e["response_ms"]) / 1000.0)
            extra.append(e["response_ms"] - args.wait_ms)
            if e.get("display_lag_ms") is not None:
                lags.append(e["display_lag_ms"])
            offsets.append(e["clock_offset_ms"])
            rtts.append(e["clock_rtt_ms"])
    print(
        f"console timing: {len(rows)} trials, {len(errors)} answers logged as decisions, network {args.network_ms:g} ms"
    )
    print(f"  effect-time error: max |{max(abs(x) for x in errors) * 1000:.2f}| ms (steps of 10 ms)")
    print(f"  response - scripted wait: median {statistics.median(extra):.1f} ms, max {max(extra):.1f} ms")
    if lags:
        print(f"  display lag: median {statistics.median(lags):.1f} ms, max {max(lags):.1f} ms")
    print(
        f"  clock offset estimate: max |{max(abs(x) for x in offsets):.2f}| ms, "
        f"round trip median {statistics.median(rtts):.2f} ms"
    )
    print(
        f"  pacing: worst step {max(float(r['max_pacing_lag_ms']) for r in rows):.1f} ms late, "
        f"{sum(int(r['steps_behind']) for r in rows)} steps more than one step late "
        f"of {sum(int(r['steps']) for r in rows)}"
    )
    print(f"  late answers: {sum(int(r['late_answers']) for r in rows)}")
    shutil.rmtree(out, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
