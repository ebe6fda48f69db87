"""Test utilities for granpetsc plugin authors.

:func:`check_closure` is the closure conformance kit (:mod:`granpetsc.testing.conformance`); it is
also available as the pytest fixture ``closure_conformance`` (:mod:`granpetsc.testing.pytest_plugin`,
registered through the ``pytest11`` entry point, so any test suite run in an environment where
granpetsc is installed can use it without imports). :func:`reduced_coefficients` converts a
closure's public coefficients to the reduced form of published tables. :func:`check_wall`,
:func:`check_forcing` and :func:`check_model` are the kits of the other plugin groups
(:mod:`granpetsc.testing.plugin_kits`).
"""

from .conformance import CHECKS, ConformanceReport, check_closure
from .plugin_kits import PluginReport, check_forcing, check_model, check_wall
from .reduced import reduced_coefficients

__all__ = ["CHECKS", "ConformanceReport", "PluginReport", "check_closure", "check_forcing",
           "check_model", "check_wall", "reduced_coefficients"]
