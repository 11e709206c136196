"""The open benchmark: certified reference solutions and the scoring of anyone's results.

* :mod:`.quantities` -- the quantity names and how to read them off a computation.
* :mod:`.reference` -- benchmark problems, two-route reference values with earned
  uncertainties, ``reference/solutions/*.json`` (build, read, validate).
* :mod:`.score` -- a results file (CSV or JSON) scored against the references.
"""
