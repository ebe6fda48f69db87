"""pytest plugin (entry point ``pytest11``: ``granpetsc``) exposing the closure conformance kit.

Any test suite run in an environment where granpetsc is installed gets the fixture::

    def test_my_closure(closure_conformance):
        report = closure_conformance(MyClosure, g0="carnahan_starling")   # constructor kwargs
        print(report)

The fixture returns :func:`granpetsc.testing.conformance.check_closure` itself.  This module imports
only numpy and granpetsc.testing, so loading it costs every pytest run in the environment nothing.
"""

import pytest

from granpetsc.testing.conformance import check_closure


@pytest.fixture
def closure_conformance():
    """The closure conformance kit: ``closure_conformance(ClosureClass, **constructor_kwargs)``."""
    return check_closure
