"""A regular (non-editable) install: the wheel carries the built-in scenarios and runs from any folder."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from lavqa_sumo.core.resources import BUILTIN_SCENARIOS, DATA_FOLDERS, data_root

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    from hatchling.builders.wheel import WheelBuilder

    out = tmp_path_factory.mktemp("wheel")
    (path,) = list(WheelBuilder(str(ROOT)).build(directory=str(out), versions=["standard"]))
    return Path(path)


def test_the_wheel_carries_every_file_of_the_data_folders(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {
        f"lavqa_sumo/data/{p.relative_to(ROOT).as_posix()}"
        for folder in DATA_FOLDERS
        for p in (ROOT / folder).rglob("*")
        if p.is_file()
    }
    assert shipped and shipped <= names
    for name in BUILTIN_SCENARIOS:
        assert f"lavqa_sumo/data/experiments/{name}.toml" in names
    assert "lavqa_sumo/data/experiments/paper.toml" in names
    assert not any(n.startswith(("networks/", "routes/", "experiments/", "tests/")) for n in names)
    assert "lavqa_sumo/console/static/index.html" in names  # the console's page


def test_the_source_checkout_is_the_data_root_of_an_editable_install():
    assert data_root() in (ROOT, Path(sys.modules["lavqa_sumo"].__file__).parent / "data")


@pytest.mark.sumo
def test_an_installed_wheel_runs_a_sweep_from_an_unrelated_folder(wheel, tmp_path):
    target = tmp_path / "site"
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-compile", "--target", str(target)]
    subprocess.run([*pip, str(wheel)], check=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}  # the installed copy, ahead of the checkout
    code = "import lavqa_sumo, lavqa_sumo.core.resources as r; print(lavqa_sumo.__file__); print(r.data_root())"
    probe = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert probe.returncode == 0, probe.stderr
    module_file, data = probe.stdout.split()
    assert Path(module_file).is_relative_to(target) and Path(data) == target / "lavqa_sumo" / "data"
    out = tmp_path / "out"
    args = "--scenario merge --methods proceed --trials 2 --latency-ms 200 --workers 1 --quiet --no-figures".split()
    sweep = [sys.executable, "-m", "lavqa_sumo.sweep", *args, "--out", str(out)]
    done = subprocess.run(sweep, cwd=elsewhere, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (out / "summary.csv").is_file() and len((out / "trials.csv").read_text().splitlines()) == 3
