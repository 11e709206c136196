"""The Chebyshev basis of the collocation (re-exported from :mod:`rftbench.chebyshev`, where it
lives below the formulations so that the spectral time-stepper ``spectral_ct`` shares it)."""
from ..chebyshev import ChebyshevSpace, clenshaw_curtis, lobatto_nodes

__all__ = ["ChebyshevSpace", "lobatto_nodes", "clenshaw_curtis"]
