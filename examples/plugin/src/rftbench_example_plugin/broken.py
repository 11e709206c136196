"""A deliberately broken plugin formulation: the verification battery must FAIL it.

``BrokenDeclaredOrder`` is Method (a) *as printed* -- whose end closures are first order in
space (``rftbench.formulations.method_a.MethodAPrinted``) -- declared second order.  The
battery measures order ~1 and fails the checks that use the declared space order.
"""
from rftbench.formulations.method_a import MethodAPrinted

__all__ = ["BrokenDeclaredOrder"]


class BrokenDeclaredOrder(MethodAPrinted):
    """First-order closures declared second order (deliberately wrong)."""

    name = "example_broken"
    description = "example plugin, deliberately broken: first-order end closures declared second order"
    paper_ref = "sec:numerics (our_disc0-our_disc2 as printed)"
    space_order = 2.0          # wrong: the scheme is first order in space
