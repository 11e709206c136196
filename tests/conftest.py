"""Shared test configuration: hypothesis profiles.

``ci`` (selected when the environment variable CI is set; ``.ci/run`` exports CI=true) is
derandomised, so a CI run is reproducible; ``dev`` (default, or ``HYPOTHESIS_PROFILE``) draws
fresh examples.  Neither sets ``max_examples``: every property test chooses its own with
``@settings(max_examples=...)`` according to the cost of one example (a direct BVP solve, a
time-stepper run, an arithmetic identity)."""
import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow], print_blob=True)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))
