"""The console end to end in a real browser: the server, SUMO in real time, Debian's headless Chromium
driven by Playwright (never a downloaded browser: ``CHROMIUM`` or ``chromium`` on the PATH; .ci/run
installs Debian's package). A question is answered by key; its effect time must be asked + injected
network delay + measured response (within one step), and the trial's row written."""

from __future__ import annotations

import csv
import json
import subprocess
import time
from pathlib import Path

import psutil
import pytest

from lavqa_sumo.console.drive import CHROMIUM_ARGS, chromium_path, start_console

STEP_S = 0.01
NETWORK_MS = 800.0
"""Round trip: 400 ms downlink, so the page's own lag (tens of ms, more on a loaded machine) stays within
it and the answer arrives before its effect time (else it is recorded as late and takes effect at once)."""
WAIT_S = 0.5
"""The test waits this long after the question is on screen before pressing the key."""


class Console:
    """``python -m lavqa_sumo.console`` in a subprocess (:func:`lavqa_sumo.console.drive.start_console`)."""

    def __init__(self, out: Path, *args: str):
        self.proc, self.url = start_console("--out", str(out), *args, stderr=subprocess.PIPE)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=20)


def rows(out: Path) -> list[dict]:
    with open(out / "trials.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def browser(warm_console):
    """Chromium, once the console's compiled kernels are on disk (``conftest.warm_console``): in a fresh
    clone the console's process would otherwise compile them before its first question, beyond the
    page's waits."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        path = chromium_path()
        assert path, "no Chromium: install Debian's chromium package (.ci/run does) or set CHROMIUM"
        b = p.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        yield b
        b.close()


def open_page(browser, url):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(url)
    page.wait_for_function("window.consoleState && window.consoleState.connected", timeout=20_000)
    return page, errors


def _open_after(after_id: int) -> str:
    return (
        f"(() => {{ const q = document.getElementById('question'); return q.dataset.state === 'open' "
        f"&& Number(q.dataset.questionId) > {after_id}; }})()"
    )


OPEN_ID = (
    "(() => { const q = document.getElementById('question'); "
    "return q.dataset.state === 'open' ? Number(q.dataset.questionId) : null; })()"
)
FINISHED = "document.querySelector('#trial-state[data-state=finished]') !== null"


def next_question_or_end(page, after_id: int = 0, timeout_ms: int = 40_000, end: bool = True) -> int | None:
    """The id of the next question after ``after_id`` once it is open (and shown: the page takes its
    "shown" timestamp two animation frames after the question is in the DOM), or None once the trial has
    finished, whichever comes first (``end=False``: only a question). A question withdrawn in those frames
    (the trial moved on) is not the one: it waits for the next."""
    until = f"{FINISHED} || {_open_after(after_id)}" if end else _open_after(after_id)
    while True:
        page.wait_for_function(until, timeout=timeout_ms)
        if not page.evaluate(_open_after(after_id)):
            return None  # finished
        page.wait_for_timeout(50)
        question_id = page.evaluate(OPEN_ID)
        if question_id is not None and question_id > after_id:
            return int(question_id)


def wait_question(page, after_id: int = 0, timeout_ms: int = 40_000) -> int:
    question_id = next_question_or_end(page, after_id, timeout_ms, end=False)
    assert question_id is not None
    return question_id


@pytest.mark.sumo
def test_a_person_answers_in_the_browser_and_the_answer_takes_effect_on_time(browser, tmp_path):
    out = tmp_path / "console"
    console = Console(
        out, "--scenario", "right_turn", "--mode", "lavqa", "--trials", "1", "--network-ms", f"{NETWORK_MS:g}",
        "--break-s", "0", "--exit-when-done",
    )  # fmt: skip
    try:
        page, errors = open_page(browser, console.url)
        page.wait_for_selector("#trial-state[data-state=waiting]", timeout=20_000)
        page.keyboard.press("Space")
        page.wait_for_selector("#trial-state[data-state=running]", timeout=20_000)
        q1 = wait_question(page)
        assert page.inner_text("#question-text").startswith("Can I turn right")
        time.sleep(WAIT_S)
        page.keyboard.press("y")  # yield, by its letter
        page.wait_for_selector("#question[data-state=answered]", timeout=5_000)
        q2 = wait_question(page, q1)
        page.keyboard.press("1")  # turn, by its number: the yield is released
        # every later question answered "turn" until the trial ends
        last: int | None = q2
        while (last := next_question_or_end(page, last)) is not None:
            page.keyboard.press("1")
        page.wait_for_selector("#trial-state[data-state=finished]", timeout=60_000)
        state = page.evaluate("window.consoleState")
        assert console.proc.wait(timeout=30) == 0  # --exit-when-done
        assert not errors, errors
    finally:
        console.stop()

    (row,) = rows(out)
    assert row["method"] == "human_lavqa" and row["error"] == ""
    log = {e["id"]: e for e in json.loads(row["question_log"])}
    first = log[q1]
    assert first["answer"] == "yield" and first["status"] == "executed" and first["via"] == "key"
    # the measured response: at least the test's own wait, and not much more
    assert WAIT_S * 1000 <= first["response_ms"] < WAIT_S * 1000 + 1500
    # the effect: asked + injected network delay + measured response, within one step
    assert first["network_ms"] == NETWORK_MS
    expected = first["asked_s"] + (first["network_ms"] + first["response_ms"]) / 1000.0
    assert abs(first["effect_s"] - expected) <= STEP_S
    assert first["shown_s"] == pytest.approx(first["asked_s"] + NETWORK_MS / 2000.0)
    # and it is what the ego did: it started braking then, and the go released it
    assert row["braked"] == "True" and float(row["brake_time_s"]) == pytest.approx(first["effect_s"])
    assert int(row["released"]) >= 1 and "late_ms" not in first
    assert 0 <= int(row["late_answers"]) <= int(row["answered"])  # a late one is counted, never lost
    # the clocks: one machine, so the offset estimate is near zero; the page's own display lag is small
    assert abs(float(state["clockOffsetMs"])) < 50 and abs(first["clock_offset_ms"]) < 50
    assert -50 < first["display_lag_ms"] < 1000
    responses = [v for v in row["question_response_ms"].split(";") if v]
    assert len(responses) == int(row["answered"]) >= 2
    with open(out / "delays.csv", newline="") as f:
        delays = list(csv.DictReader(f))
    assert len(delays) == int(row["answered"])
    assert float(delays[0]["delay_ms"]) == pytest.approx(NETWORK_MS + first["response_ms"], abs=1e-3)
    assert (out / "summary.csv").exists() and (out / "config.json").exists()


@pytest.fixture
def orphans():
    """Processes to kill when the test is over: a killed server's simulation process outlives it (an
    orphan that would otherwise stay, with its libsumo, until the machine restarts)."""
    procs: list = []
    yield procs
    for p in procs:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass


@pytest.mark.sumo
def test_a_closed_tab_interrupts_the_trial_and_the_study_resumes_after_a_killed_server(browser, tmp_path, orphans):
    out = tmp_path / "study"
    args = ("--scenario", "right_turn", "--mode", "study", "--trials", "2", "--network-ms", "200", "--break-s", "0")
    console = Console(out, *args)
    try:
        page, errors = open_page(browser, console.url)
        page.keyboard.press("Space")
        q = wait_question(page)
        page.close()  # the tab closed mid-trial: the trial is interrupted, nothing recorded
        time.sleep(1.0)
        assert not (out / "trials.jsonl").exists() or (out / "trials.jsonl").read_text() == ""
        page, errors = open_page(browser, console.url)
        page.wait_for_selector("#trial-state[data-state=paused]", timeout=10_000)
        page.keyboard.press("Space")  # resume: the interrupted trial runs again, answered "turn" throughout
        last = 0
        while not (out / "trials.jsonl").exists() or not (out / "trials.jsonl").read_text().strip():
            try:
                last = wait_question(page, last, timeout_ms=3_000)
                page.keyboard.press("1")
            except Exception:
                pass
        page.keyboard.press("p")  # pause before the next trial can start
        assert q >= 1
    finally:
        orphans.extend(psutil.Process(console.proc.pid).children(recursive=True))
        console.proc.kill()  # a killed server: the finished trial's record survives
        console.proc.wait(timeout=20)
    done = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines() if line.strip()]
    assert len(done) == 1
    console = Console(out, *args, "--exit-when-done")  # the same command resumes the study
    try:
        page, errors = open_page(browser, console.url)
        page.wait_for_selector("#trial-state[data-state=paused]", timeout=10_000)
        assert "1 of 2 trials already recorded" in page.inner_text("#status")
        page.keyboard.press("Space")
        last = 0
        while console.proc.poll() is None:
            try:
                last = wait_question(page, last, timeout_ms=2_000)
                page.keyboard.press("1")
            except Exception:
                pass
        assert console.proc.returncode == 0
        assert not errors, errors
    finally:
        console.stop()
    table = rows(out)
    assert sorted(r["method"] for r in table) == ["human_baseline", "human_lavqa"]
    assert {r["trial"] for r in table} == {"0"}  # one trial, seen once in each view
    config = json.loads((out / "config.json").read_text())
    assert [o["method"] for o in config["order"]] in (
        ["human_baseline", "human_lavqa"],
        ["human_lavqa", "human_baseline"],
    )
