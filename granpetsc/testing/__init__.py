"""Test utilities for granpetsc plugin authors.

:func:`check_closure` is the closure conformance kit (:mod:`granpetsc.testing.conformance`); it is
also available as the pytest fixture ``closure_conformance`` (:mod:`granpetsc.testing.pytest_plugin`,
registered through the ``pytest11`` entry point, so any test suite run in an environment where
granpetsc is installed can use it without imports). :func:`reduced_coefficients` converts a
closure's public coefficients to the reduced form of published tables.
"""

from .conformance import CHECKS, ConformanceReport, check_closure
from .reduced import reduced_coefficients

__all__ = ["CHECKS", "ConformanceReport", "check_closure", "reduced_coefficients"]
