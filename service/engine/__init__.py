"""The model's arithmetic: pure NumPy and compiled kernels; no HTTP, no pydantic.

Cells are ``(row, col)``; arrays of cells are ``(n, 2)`` integer arrays. ``slowness``
is ``1 / (1 - r)`` per cell with ``inf`` on NO-GO; ``sampling`` is ``(res_y, res_x)``.
"""
