"""Every command of README.md's Commands block runs as written, in order, from the repository root."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def _commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Commands\n.*?```sh\n(.*?)```", text, re.S)
    assert block, "README.md has no Commands block"
    return [line for line in block.group(1).splitlines() if line.strip()]


COMMANDS = _commands()


def test_the_block_names_every_command():
    from bipedsim.cli import build_parser

    commands = set(build_parser()._subparsers._group_actions[0].choices)
    shown = {shlex.split(c)[1] for c in COMMANDS if c.startswith(".venv/bin/bipedsim ")}
    assert shown == commands, f"commands the README does not show: {commands - shown}"


SLOW = ("atrias8", "fivelink")
"""Commands on these scenarios take minutes: the slow tier runs them."""


@pytest.mark.parametrize("command", [pytest.param(c, marks=pytest.mark.slow) if any(s in c for s in SLOW) else c
                                     for c in COMMANDS])
def test_readme_command_runs(command):
    argv = shlex.split(command)
    assert argv[0].startswith(".venv/bin/"), f"README command not run from .venv/bin: {command}"
    argv[0] = str(BIN / argv[0].removeprefix(".venv/bin/"))  # this test's own environment
    process = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    assert process.returncode == 0, f"{command}\n{process.stdout[-2000:]}\n{process.stderr[-2000:]}"
    assert "Traceback" not in process.stderr
