"""The README's objective walk-through, run with curl against a real server."""

from __future__ import annotations

import re
import shlex
import subprocess

from conftest import DEFAULT_RASTERS, REPO, Server

from service.config import Settings

MARK = "objective-walkthrough"


def walkthrough() -> list[tuple[str, list[str]]]:
    """``(command, expected fragments)`` in the README's order."""
    text = (REPO / "README.md").read_text()
    block = text.split(f"<!-- {MARK} -->")[1].split(f"<!-- /{MARK} -->")[0]
    steps: list[tuple[str, list[str]]] = []
    command = ""
    for line in block.splitlines():
        if line.startswith("curl") or command:
            command += line.rstrip("\\") + " "
            if not line.endswith("\\"):
                steps.append((command, []))
                command = ""
        elif line.startswith("# -> "):
            steps[-1][1].append(line[5:])
    return steps


def test_readme_objective_walkthrough(tmp_path):
    steps = walkthrough()
    assert len(steps) == 8 and all(expected for _, expected in steps)
    settings = Settings(rasters=DEFAULT_RASTERS, state_dir=tmp_path / "state")
    with Server(settings) as s:
        for command, expected in steps:
            args = [a.replace("localhost:8000", s.url) for a in shlex.split(command)]
            out = subprocess.run(args, capture_output=True, text=True, timeout=60).stdout
            squeezed = re.sub(r"\s", "", out)
            for fragment in expected:
                assert re.sub(r"\s", "", fragment) in squeezed, (command, fragment, out[:600])
