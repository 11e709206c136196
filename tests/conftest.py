"""Shared test configuration: hypothesis profiles (derandomised ``ci`` when CI is set)."""
import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, max_examples=30, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow], print_blob=True)
settings.register_profile("dev", max_examples=30, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))


def pytest_unconfigure(config):
    """MUMPS (inside CasADi) prints a banner on the C-level stdout when solver objects are freed
    at interpreter exit; send fd 1 to /dev/null once pytest has printed its summary, so the
    summary stays the last line of the log."""
    import os
    import sys

    sys.stdout.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
