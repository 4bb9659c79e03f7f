"""Straight-line cells."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from service.engine.line import straight_line_cells

coord = st.integers(-50, 50)


@given(coord, coord, coord, coord)
def test_line_is_gapless_and_ends_right(r0, c0, r1, c1):
    cells = straight_line_cells((r0, c0), (r1, c1))
    assert tuple(cells[0]) == (r0, c0) and tuple(cells[-1]) == (r1, c1)
    steps = np.abs(np.diff(cells, axis=0))
    assert len(cells) == max(abs(r1 - r0), abs(c1 - c0)) + 1
    assert (steps.max(axis=1, initial=1) == 1).all()


def test_doc_examples():
    assert straight_line_cells((0, 0), (0, 3)).tolist() == [[0, 0], [0, 1], [0, 2], [0, 3]]
    assert straight_line_cells((2, 2), (0, 0)).tolist() == [[2, 2], [1, 1], [0, 0]]
