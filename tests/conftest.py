"""Shared test configuration: hypothesis profiles.

``ci`` (selected when the environment variable CI is set; ``.ci/run`` exports CI=true) is
derandomised, so a CI run is reproducible; ``dev`` (default, or ``HYPOTHESIS_PROFILE``) draws
fresh examples.  Neither sets ``max_examples``: every property test chooses its own with
``@settings(max_examples=...)`` according to the cost of one example (a direct BVP solve, a
time-stepper run, an arithmetic identity).

BLAS: the command line's setting (:func:`rftbench._blas.pin_blas_env`: one thread unless
``RFTBENCH_BLAS_THREADS`` or the user's own variables say otherwise), pinned here before numpy
loads, so tests calling the modules directly run as the API and the CLI do."""
import os

from rftbench._blas import pin_blas_env

pin_blas_env()

from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("ci", derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow], print_blob=True)
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))
