"""The registry's shipped data: cases 8 and 9 are the linear optima, recomputed here."""
import numpy as np
import pytest

from rftbench.cases import get_case, optimum_coefficients
from rftbench.linear.optimize import norm_constrained_optima


@pytest.mark.parametrize("index,name", [(0, "8"), (1, "9")])
def test_shipped_optimum_coefficients_are_the_linear_optimum(index, name):
    opt = norm_constrained_optima()[index]
    data = optimum_coefficients(name)
    # the closed-form optimum is unique up to the sign rule fixed in norm_constrained_optima
    np.testing.assert_allclose(data["a"], opt.a, rtol=0, atol=1e-13)
    np.testing.assert_allclose(data["b"], opt.b, rtol=0, atol=1e-13)
    assert data["mean_speed"] == pytest.approx(opt.mean_speed, rel=1e-12)
    s = np.linspace(0.0, 1.0, 33)
    for deriv in range(3):
        np.testing.assert_allclose(get_case(name).forcing.kappa0(s, 0.37, deriv),
                                   opt.forcing.kappa0(s, 0.37, deriv), rtol=1e-13, atol=1e-12)


def test_importing_cases_runs_no_optimisation():
    import subprocess
    import sys

    code = ("import sys, rftbench.cases as c; c.get_case('8').forcing; "
            "assert 'rftbench.linear.optimize' not in sys.modules, 'optimiser imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
