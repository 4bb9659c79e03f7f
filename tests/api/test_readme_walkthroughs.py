"""The README's curl walk-throughs (scenarios, objectives), run against a real server:
each ``curl`` line of a marked block, and the fragments its ``# -> `` lines expect."""

from __future__ import annotations

import re
import shlex
import subprocess

import pytest
from conftest import DEFAULT_RASTERS, REPO, Server

from service.config import Settings


def walkthrough(mark: str) -> list[tuple[str, list[str]]]:
    """``(command, expected fragments)`` of the block ``<!-- mark -->``, in order."""
    text = (REPO / "README.md").read_text()
    block = text.split(f"<!-- {mark} -->")[1].split(f"<!-- /{mark} -->")[0]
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


@pytest.mark.parametrize("mark", ["scenario-walkthrough", "objective-walkthrough"])
def test_readme_walkthrough(tmp_path, mark):
    steps = walkthrough(mark)
    assert len(steps) == 8 and all(expected for _, expected in steps)
    settings = Settings(rasters=DEFAULT_RASTERS, state_dir=tmp_path / "state")
    with Server(settings) as s:
        for command, expected in steps:
            args = [a.replace("localhost:8000", s.url) for a in shlex.split(command)]
            out = subprocess.run(args, capture_output=True, text=True, timeout=60).stdout
            squeezed = re.sub(r"\s", "", out)
            for fragment in expected:
                assert re.sub(r"\s", "", fragment) in squeezed, (command, fragment, out[:600])
