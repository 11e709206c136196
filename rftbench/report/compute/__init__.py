"""The report's computations, one ``compute_<key>(ctx) -> dict`` per section.

Each runs the solves (through ``ctx.compute``, the sweep store), records claim verdicts and
verification-matrix rows on ``ctx``, writes the section's data files, and returns plain data
(numbers, small arrays) for the section's ``render_<key>``.  No module of this package imports
a plotting library: the numbers of the report can be computed and tested without one.
"""
