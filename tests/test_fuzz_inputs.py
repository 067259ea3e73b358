"""Bad input never reaches a traceback (issue 14, "Reliability under faults"): seeded, bounded fuzzing
of the files a sweep reads: a scenario file, a study config, a route file and a network file, each
mutated (random bytes, truncation, values of the wrong type, huge and non-finite numbers, missing and
duplicated lines). Every case either exits 2 with one line naming the file and leaves no output folder
behind, or runs (exit 0, or 1 when trials failed with their reason recorded)."""

import contextlib
import io
import shutil

import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from lavqa_sumo import sweep

pytestmark = pytest.mark.sumo

ODD_VALUES = ("nan", "inf", "-inf", "1e400", "-1", "0", "99999999999999999999", '"text"', "[1, 2, 3]", "true", "{}")
ODD_XML = ('"nan"', '"inf"', '"-1e400"', '"x"', '""', '"1e9"', '"-5"')


@st.composite
def mutation(draw, text: bytes, xml: bool):
    """One mutation of a file's bytes."""
    lines = text.split(b"\n")
    kind = draw(st.sampled_from(["bytes", "truncate", "value", "drop", "duplicate"]))
    if kind == "bytes":
        at = draw(st.integers(0, len(text)))
        junk = draw(st.binary(min_size=1, max_size=4))
        return text[:at] + junk + text[at:]
    if kind == "truncate":
        return text[: draw(st.integers(0, max(0, len(text) - 1)))]
    i = draw(st.integers(0, len(lines) - 1))
    if kind == "drop":
        return b"\n".join(lines[:i] + lines[i + 1 :])
    if kind == "duplicate":
        return b"\n".join(lines[: i + 1] + lines[i:])
    line = lines[i].decode("utf-8")
    if xml:  # an attribute's value
        parts = line.split('="')
        if len(parts) < 2:
            return text
        j = draw(st.integers(1, len(parts) - 1))
        rest = parts[j].split('"', 1)
        parts[j] = draw(st.sampled_from(ODD_XML))[1:] + (rest[1] if len(rest) > 1 else "")
        new = '="'.join(parts)
    else:  # a key's value
        if "=" not in line or line.lstrip().startswith("#"):
            return text
        new = line.split("=", 1)[0] + "= " + draw(st.sampled_from(ODD_VALUES))
    return b"\n".join(lines[:i] + [new.encode("utf-8")] + lines[i + 1 :])


def _setup(tmp_path, root):
    """A folder with a study config, a scenario, its route and network files, all of one's own."""
    d = tmp_path / "in"
    d.mkdir(exist_ok=True)
    shutil.copy(root / "networks" / "merge.net.xml", d / "merge.net.xml")
    shutil.copy(root / "routes" / "merge.rou.xml", d / "merge.rou.xml")
    text = (root / "experiments" / "merge.toml").read_text()
    text = text.replace("../networks/merge.net.xml", "merge.net.xml").replace(
        "../routes/merge.rou.xml", "merge.rou.xml"
    )
    (d / "scenario.toml").write_text(text)
    (d / "study.toml").write_text(
        '[sweep]\nscenarios = ["scenario.toml"]\nlatency_ms = [200]\nmethods = ["proceed"]\ntrials = 1\n'
        "seed = 5\nworkers = 1\n\n[sweep.operator]\nrisk_threshold = 0.3\nhorizon_s = 0.4\n"
    )
    return d


def _serial(items, work, on_done, workers: int = 1, timeout_s=None, groups=None) -> None:
    """The sweep's trials run one after another in this process: a stand-in for the worker processes,
    where only the TOML files are mutated and SUMO reads the scenario's own valid network and routes."""
    for i, item in enumerate(items):
        try:
            result = work(item)
        except Exception as exc:  # what a worker reports
            on_done(i, None, f"{type(exc).__name__}: {exc}")
        else:
            on_done(i, result, None)


def _run(d, out) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            # one trial per scenario whatever the mutation left of the study's size (a dropped line is
            # the default: 100 trials); the file's values are still read and checked
            rc = sweep.main(
                ["--config", str(d / "study.toml"), "--out", str(out), "--quiet", "--no-figures"]
                + ["--trials", "1", "--latency-ms", "200", "--methods", "proceed"]
            )
        except SystemExit as exc:  # argparse
            rc = int(exc.code or 0)
    return rc, err.getvalue()


CASES = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _check(tmp_path, root, name: str, mutate) -> None:
    d = _setup(tmp_path, root)
    target = d / name
    target.write_bytes(mutate(target.read_bytes()))
    out = tmp_path / "out"
    shutil.rmtree(out, ignore_errors=True)
    rc, err = _run(d, out)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if rc == 2:
        assert len(lines) == 1 and "Traceback" not in err, err
        assert str(d) in lines[0] or "--" in lines[0], lines[0]  # names the file (or the flag it set)
        assert not out.exists(), "bad input left an output folder behind"
    else:
        assert rc in (0, 1), (rc, err)
        assert "Traceback" not in err
        assert (out / "trials.csv").is_file()


@pytest.mark.parametrize(
    "name, xml, examples",
    # the XML files are read by SUMO too, so their cases run in the sweep's real worker processes
    # (seconds each): fewer of them
    [("scenario.toml", False, 30), ("study.toml", False, 30), ("merge.rou.xml", True, 8), ("merge.net.xml", True, 8)],
)
def test_a_mutated_input_file_exits_2_with_one_line_or_runs(tmp_path, root, monkeypatch, name, xml, examples):
    if not xml:
        from lavqa_sumo.study import executor

        monkeypatch.setattr(executor, "run_isolated", _serial)
    base = (_setup(tmp_path, root) / name).read_bytes()

    @seed(20261213)
    @settings(CASES, max_examples=examples)
    @given(mutation(base, xml))
    def case(mutated):
        _check(tmp_path, root, name, lambda _: mutated)

    case()


def test_a_non_utf8_byte_in_a_scenario_file_is_one_line(tmp_path, root):
    d = _setup(tmp_path, root)
    (d / "scenario.toml").write_bytes(b'name = "x\xff"\n' + (d / "scenario.toml").read_bytes())
    rc, err = _run(d, tmp_path / "out")
    assert rc == 2 and err.strip() == (
        f"python -m lavqa_sumo.sweep: error: {d / 'scenario.toml'}: not UTF-8 text: byte 0xff at offset 9"
    )
    assert not (tmp_path / "out").exists()


def test_a_sweep_whose_every_trial_fails_still_writes_its_tables(tmp_path, root):
    # found by the fuzzing: a duplicated route id passes the loader, SUMO refuses it in every trial;
    # the summary was built from rows without the judge's columns and ended in a KeyError
    d = _setup(tmp_path, root)
    routes = (d / "merge.rou.xml").read_text()
    line = next(ln for ln in routes.splitlines() if '<route id="ego"' in ln)
    (d / "merge.rou.xml").write_text(routes.replace(line, line + "\n" + line))
    rc, err = _run(d, tmp_path / "out")
    assert rc == 1 and "1 of 1 trials failed; first: " in err and "Traceback" not in err
    assert (tmp_path / "out" / "summary.csv").is_file()
