"""The ``lavqa`` console script: one subcommand per ``python -m lavqa_sumo.X`` command, the same help, a
light ``lavqa --help``; and the command modules thin (their logic in the subpackages)."""

import ast
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import lavqa_sumo
from lavqa_sumo import cli

PACKAGE = Path(lavqa_sumo.__file__).parent
ROOT = PACKAGE.parent
ENV = {**os.environ, "COLUMNS": "100"}  # argparse wraps help to the terminal's width: the same for both


def _python_m_commands() -> list[str]:
    """Every ``python -m`` command of the package: its top-level modules (but the package's ``__init__`` and
    ``cli`` itself) and its subpackages with a ``__main__``."""
    names = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "cli"}
    names |= {p.parent.name for p in PACKAGE.glob("*/__main__.py")}
    return sorted(f"lavqa_sumo.{n}" for n in names)


COMMANDS = _python_m_commands()


def _command_files() -> list[Path]:
    """The command modules' files: the top-level modules and each ``__main__``'s module of ``main``."""
    files = [p for p in PACKAGE.glob("*.py") if p.stem != "__init__"]
    files += [PACKAGE / "console" / "app.py"]  # python -m lavqa_sumo.console: console/__main__.py runs its main
    return sorted(files)


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, env=ENV, capture_output=True, text=True, timeout=120)


def _listed(help_text: str) -> list[str]:
    """The command names ``lavqa --help`` lists (the lines of its ``commands:`` section)."""
    section = help_text.split("\ncommands:\n", 1)[1].split("\n\n", 1)[0]
    return [line.split()[0] for line in section.splitlines()]


def test_lavqa_help_lists_every_command_with_a_line(tmp_path):
    done = _run("-m", "lavqa_sumo.cli", "--help", cwd=tmp_path)
    assert done.returncode == 0 and done.stderr == ""
    listed = _listed(done.stdout)
    assert sorted(f"lavqa_sumo.{name.replace('-', '_')}" for name in listed) == COMMANDS
    assert len(listed) == len(set(listed)) == len(cli.COMMANDS)
    for line in done.stdout.split("\ncommands:\n", 1)[1].split("\n\n", 1)[0].splitlines():
        assert len(line.split(maxsplit=1)) == 2, line  # a name and its description


def test_lavqa_help_imports_neither_sumo_nor_the_heavy_libraries(tmp_path):
    done = _run("-X", "importtime", "-m", "lavqa_sumo.cli", "--help", cwd=tmp_path)
    assert done.returncode == 0
    imported = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in done.stderr.splitlines() if "|" in line}
    assert "lavqa_sumo" in imported
    assert not imported & {"libsumo", "traci", "sumolib", "numba", "matplotlib", "numpy", "pandas", "scipy"}


def test_no_command_module_imports_the_filter_the_tables_the_plots_or_sumo_before_it_runs(tmp_path):
    """Every command parses and checks its input (``--help``, a bad value: one line and exit 2) without
    filterpy (and scipy.stats with it, about 1 s of a process's start), pandas, matplotlib or SUMO: those
    are imported where a trial, a table or a figure is made."""
    heavy = ["filterpy", "scipy.stats", "pandas", "matplotlib", "libsumo", "traci", "sumolib"]
    code = "import importlib, sys\n"
    code += "".join(f"importlib.import_module({m!r})\n" for m in COMMANDS)
    code += f"print(sorted(set(sys.modules) & {set(heavy)!r}))"
    done = _run("-c", code, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def _help_of(run, monkeypatch, capsys) -> str:
    """What ``run()`` prints on stdout before it exits 0 (argparse's ``--help``)."""
    with pytest.raises(SystemExit) as exc:
        run()
    out, err = capsys.readouterr()
    assert exc.value.code in (0, None) and err == "", err
    return out


@pytest.mark.parametrize("module", COMMANDS)
def test_lavqa_command_help_is_python_m_help(module, tmp_path, monkeypatch, capsys):
    """``lavqa X --help`` against ``python -m lavqa_sumo.X --help``, the latter as ``python -m`` runs it
    (``runpy`` with ``__main__``), both in this process, so the 14 commands cost one import each; the
    test below runs one command's ``python -m`` for real."""
    import runpy

    monkeypatch.setenv("COLUMNS", ENV["COLUMNS"])
    monkeypatch.chdir(tmp_path)
    name = module.removeprefix("lavqa_sumo.").replace("_", "-")
    monkeypatch.setattr(sys, "argv", [module, "--help"])
    monkeypatch.delitem(sys.modules, module, raising=False)  # python -m runs a module not yet imported
    direct = _help_of(lambda: runpy.run_module(module, run_name="__main__", alter_sys=True), monkeypatch, capsys)
    via = _help_of(lambda: sys.exit(cli.main([name, "--help"])), monkeypatch, capsys)
    assert via == direct and via.startswith(f"usage: python -m {module} ")
    assert not list(tmp_path.iterdir())  # help writes nothing


def test_python_m_help_in_its_own_process_is_lavqa_s(tmp_path, monkeypatch, capsys):
    direct = subprocess.Popen(
        [sys.executable, "-m", "lavqa_sumo.sweep", "--help"], cwd=tmp_path, env=ENV, stdout=subprocess.PIPE
    )
    via = _run("-m", "lavqa_sumo.cli", "sweep", "--help", cwd=tmp_path)
    out, _ = direct.communicate(timeout=120)
    assert direct.returncode == 0 and via.returncode == 0 and via.stderr == ""
    assert via.stdout == out.decode() and via.stdout.startswith("usage: python -m lavqa_sumo.sweep ")


@pytest.mark.parametrize("argv", [["nosuch"], ["nosuch", "--help"], [], ["--bogus"]])
def test_an_unknown_or_missing_command_is_one_line_and_exit_2(argv, tmp_path):
    done = _run("-m", "lavqa_sumo.cli", *argv, cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lavqa: error: ") and "Traceback" not in done.stderr
    if argv:
        assert argv[0] in lines[0]


def test_the_module_spelling_of_a_command_is_accepted(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["calibrate_ttc", "--help"])
    assert exc.value.code == 0
    underscore = capsys.readouterr().out
    with pytest.raises(SystemExit):
        cli.main(["calibrate-ttc", "--help"])
    assert capsys.readouterr().out == underscore and underscore.startswith("usage: python -m lavqa_sumo.calibrate_ttc")


@pytest.mark.parametrize("command", ["jitter", "sensitivity"])
def test_the_sweeps_flags_after_the_double_dash_pass_through(command, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main([command, "--out", str(out), "--", "--trials", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"python -m lavqa_sumo.{command}: error: --trials: must be in [1, 1000000], got 0"]
    assert not out.exists()


def test_the_one_console_script_is_lavqa():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"lavqa": "lavqa_sumo.cli:main"}


# --- the command modules stay thin -----------------------------------------------------------------------

MAX_CODE_LINES = 160
"""A command module's code lines at most: lines not blank, comments, docstrings or the parser's
``add_argument`` declarations (their number follows the flags, not the logic: the sweep's 33 flags and
their help texts are about 150 lines). What is left is parsing, the calls into the subpackages and the
printing; the sweep's 157, the most, include how its flags override the sweep file, which the jitter
and sensitivity studies reuse for the flags after their ``--``."""

_DECLARATIONS = ("add_argument", "add_argument_group", "add_mutually_exclusive_group")


def _code_lines(tree: ast.Module, text: str) -> int:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            skip.update(range(node.lineno, node.end_lineno + 1))  # a docstring
        elif isinstance(node, (ast.Expr, ast.Assign)) and isinstance(node.value, ast.Call):
            func = node.value.func
            if isinstance(func, ast.Attribute) and func.attr in _DECLARATIONS:
                skip.update(range(node.lineno, node.end_lineno + 1))
    lines = text.splitlines()
    return sum(
        1 for i, line in enumerate(lines, 1) if i not in skip and line.strip() and not line.lstrip().startswith("#")
    )


@pytest.mark.parametrize("path", _command_files(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_command_module_is_thin_and_has_main(path):
    text = path.read_text()
    tree = ast.parse(text)
    mains = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "main"]
    assert mains, f"{path.name}: no main"
    args = mains[0].args
    assert [a.arg for a in args.args] == ["argv"] and isinstance(args.defaults[0], ast.Constant)
    assert args.defaults[0].value is None  # main(argv=None)
    assert _code_lines(tree, text) <= MAX_CODE_LINES, f"{path.name}: move its logic into a subpackage"
