"""The command line as a process: each subcommand starts, and starting it loads no engine.

The bad-input cases of each subcommand run in-process (``helpers.run_cli``) in their own
test files; here one subprocess per subcommand checks the installed entry point."""
import subprocess
import sys

import pytest

from helpers import run_cli

COMMANDS = ("jam", "sweep", "figures", "draw", "export", "pressure", "example", "compile")


def test_no_command_prints_the_usage_and_every_command():
    r = run_cli()
    assert r.returncode == 0 and r.stdout.startswith("usage: roughjam")
    assert all(f"    {c} " in r.stdout for c in COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_subcommand_starts_as_a_process(command):
    r = subprocess.run([sys.executable, "-m", "roughjam", command, "--help"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.startswith(f"usage: roughjam {command}"), r.stderr
    assert r.stderr == ""


def test_the_command_line_and_the_package_start_without_the_engine():
    """numba (with scipy) defines the surfaces' profiles; files, tables, Dask and plots
    load only when a command runs."""
    heavy = ("h5py", "pandas", "distributed", "matplotlib")
    code = ("import sys, roughjam, roughjam.cli; roughjam.cli.build_parser(); "
            "assert 'roughjam.protocol' not in sys.modules; "
            f"print([m for m in {heavy!r} if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", (r.stdout, r.stderr)
