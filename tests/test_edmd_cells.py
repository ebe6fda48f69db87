"""The cell lists fitted to the bed (:meth:`granpetsc_edmd.system.EDMDSystem.fit_cells`): the
grain-weighted density they are sized by, the width they take, and that the run goes on as it
would have (energy, no overlap, exact restart from a fitted state)."""

import numpy as np
import pytest

from granpetsc_edmd import kernels as K
from granpetsc_edmd.system import EDMDSystem
from granpetsc_forcing.sine import SineForcing

D, M = 1.0e-3, 1.0e-6


def closed_cylinder(n=100, **kw):
    """Elastic grains in a static closed cylinder (R = 8 d, lid at 30 d) with gravity."""
    s = EDMDSystem(n=n, diameter=D, mass=M, cell_radius=8 * D, lid_height=30 * D, **kw)
    s.place_random(11, 0.3)
    return s


def test_local_density_counts_the_other_grains_in_a_grains_cube():
    """Four grains in one cube of side 2 d and four alone: each of the first sees 3 others in
    8 d³, the others none, so n_w = (4 · 3 / 8) / 8 grains per d³."""
    s = EDMDSystem(n=8, diameter=D, mass=M, cell_radius=20 * D, lid_height=30 * D)
    lo = np.array([s.P[K.X0], s.P[K.Y0], s.P[K.Z0]])
    corner = lo + 2 * D * np.array([4, 4, 4])
    offsets = 0.5 * D + 1.05 * D * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    alone = lo + 2 * D * np.array([[1, 1, 1], [7, 1, 1], [1, 7, 1], [1, 1, 7]]) + 0.5 * D
    s.set_state(np.vstack([corner + offsets, alone]), np.zeros((8, 3)), 0.0)
    assert s.local_density() == pytest.approx(4 * 3 / 8 / 8, rel=1e-15)


def test_fit_narrows_the_cells_of_a_dense_bed():
    """Grains settled on a gently vibrated base are denser than the box average the first cells
    were sized by: the fitted cells are narrower, at least d, and match the rule."""
    s = EDMDSystem(n=400, diameter=D, mass=M, e=0.8, e_base=0.7, e_side=0.75, tc=2e-5,
                   forcing=SineForcing(frequency=50.0, acceleration=4.0), cell_radius=8 * D,
                   lid_height=60 * D, lid=False)
    s.place_random(5, 0.3)
    before = s.cell_width
    s.run(100_000)
    density = s.local_density()
    assert (s.NEIGHBOURS_PER_CELL / density) ** (1 / 3) < 1.0     # the bed wants cells below d
    width = s.fit_cells()
    assert width == s.cell_width == D                               # and gets d
    assert width < 0.8 * before
    s.NEIGHBOURS_PER_CELL = 1.0                                     # a target within [d, 3d]
    expect = D * (s.NEIGHBOURS_PER_CELL / s.local_density()) ** (1 / 3)
    assert D < expect < 3 * D
    width = s.fit_cells()
    ncx = s.P[K.NCX]
    assert width == s.cell_width and expect <= width < expect * (1.0 + 1.0 / ncx)


def test_fit_keeps_energy_and_no_overlap():
    """Elastic grains: the fit moves every grain along its flight (energy unchanged to
    round-off), and 200 000 collisions after it conserve energy to 1e-10 without overlap."""
    s = closed_cylinder(debug=True)
    s.run(50_000)
    e0 = s.energy()
    s.NEIGHBOURS_PER_CELL = 4.0              # wider cells than the automatic ones
    assert s.fit_cells() is not None
    assert abs(s.energy() / e0 - 1.0) < 1e-14
    s.run(s.collisions + 200_000)
    c = s.counts()
    assert c["overlaps"] == 0 and c["max_overlap_rel"] < 1e-9
    assert abs(s.energy() / e0 - 1.0) < 1e-10


def test_a_fitted_state_restores_bit_for_bit():
    """A system restored from a fitted state (another cell grid than a fresh system's) goes on
    exactly as the original."""
    a = closed_cylinder()
    a.run(20_000)
    a.NEIGHBOURS_PER_CELL = 4.0
    a.fit_cells()
    a.run(a.collisions + 10_000)
    b = closed_cylinder()
    assert b.cell_width != a.cell_width
    b.from_state(a.state())
    for s in (a, b):
        s.run(s.collisions + 30_000)
    for name in ("gs", "gi", "head", "hkey", "heap", "ist"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_given_cells_and_periodic_boxes_are_not_fitted():
    s = closed_cylinder(cell_size=1.5 * D)
    s.run(10_000)
    s.NEIGHBOURS_PER_CELL = 4.0
    assert s.fit_cells() is None and s.cell_width == pytest.approx(16 * D / 10)
    box = EDMDSystem(n=50, diameter=D, mass=M, geometry="periodic", box=10 * D)
    box.place_random(1, 1.0)
    box.NEIGHBOURS_PER_CELL = 4.0
    assert box.fit_cells() is None


def test_fit_caps_the_number_of_cells():
    """A dense bed on the base of a tall, wide box: the fitted cells stay within
    MAX_CELLS_PER_GRAIN cells a grain."""
    s = EDMDSystem(n=400, diameter=D, mass=M, e=0.8, e_base=0.7, e_side=0.75, tc=2e-5,
                   forcing=SineForcing(frequency=50.0, acceleration=4.0), cell_radius=8 * D,
                   lid_height=60 * D, lid=False)
    s.place_random(5, 0.3)
    s.run(100_000)
    s.MAX_CELLS_PER_GRAIN = 2
    width = s.fit_cells()
    assert width is not None and s.head.size <= 2 * s.n
    s.run(s.collisions + 20_000)                      # and it still runs
    assert s.counts()["collisions"] >= 120_000
