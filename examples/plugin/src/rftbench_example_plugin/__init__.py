"""Example rftbench plugin: one formulation registered through the ``rftbench.formulations``
entry point (see ``pyproject.toml``).

``ExampleMethodA`` re-uses Method (a)'s consistent second-order scheme under another name, with
its own declared tuning; the verification battery
(``rftbench verify --method example_method_a``) must pass on it.  A plugin author's own test::

    from rftbench.testing import check_formulation
    from rftbench_example_plugin import ExampleMethodA

    def test_battery():
        m = check_formulation(ExampleMethodA, quick=True)
        assert m.passed, m.to_text()

``rftbench_example_plugin.broken`` holds a deliberately broken variant, which must fail.
"""
from rftbench.formulations import Tuning
from rftbench.formulations.method_a import MethodA

__version__ = "0.1.0"
__all__ = ["ExampleMethodA"]


class ExampleMethodA(MethodA):
    """Method (a) (consistent, second order in space; IDAS or fixed-step BDF2) as a plugin."""

    name = "example_method_a"
    description = "example plugin: Method (a)'s consistent scheme re-registered by entry point"
    paper_ref = "sec:numerics (as method_a)"
    space_order = 2.0
    time_order = 2.0
    # declared data the battery runs at (the class attribute; without it, rftbench derives a
    # default from step_modes and time_order)
    tuning = Tuning(ns=(16, 32, 64, 128, 256), ns_quick=(8, 16, 32, 64, 128),
                    dts=(0.17 / 100, 0.17 / 200, 0.17 / 400, 0.17 / 800, 0.17 / 1600),
                    rtols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9), rtol_fine=1e-9,
                    dt_fine=1e-3, dt_swim=1e-3)
