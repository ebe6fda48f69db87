"""granpetsc_column: the thesis's chapter-7 scaled, steady, inviscid 1-D column (``scaled_column``).

:mod:`.closures` holds the scaled constitutive relations (Eq. 7.6–7.8), :mod:`.chebyshev` the
spectral toolkit, :mod:`.solver` the boundary-value problem in the mass coordinate (Eq. 7.12–7.15),
:mod:`.cphi` the base-flux coefficient C_φ (Eq. 7.16) and its fit, :mod:`.model` the
``granpetsc.models`` entry point.
"""
