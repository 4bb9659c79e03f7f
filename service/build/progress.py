"""Progress bars per build stage on a terminal (tqdm), silent otherwise."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

from tqdm import tqdm


class Progress:
    """``with progress.stage("slope", total=n) as bar: bar.update()``; no output if disabled."""

    def __init__(self, enabled: bool = False) -> None:
        self.enabled = enabled

    @classmethod
    def for_terminal(cls, quiet: bool = False) -> Progress:
        return cls(enabled=not quiet and sys.stderr.isatty())

    @contextmanager
    def stage(self, name: str, total: int = 1) -> Iterator[tqdm]:
        bar = tqdm(
            total=total,
            desc=f"{name:<28}",
            disable=not (self.enabled and total),
            file=sys.stderr,
            unit="step",
            leave=True,
            dynamic_ncols=True,
        )
        try:
            yield bar
        finally:
            bar.close()


QUIET = Progress(enabled=False)
