"""The 1-D column of the kinetic-theory model (entry point ``granpetsc.models: kinetic_z``).

The same equations, closures, walls (base and lid), forcings, TS time stepping (vibrating base) and
steady solver (static base) as :mod:`granpetsc.hydro.model`, with no radial terms solved: a
laterally uniform column of the cell's cross-section π R². The unknowns are φ, θ (cell centres)
and the axial velocity v (north faces, the 2-D grid's staggering in z) on a 1-D DMDA in z with
dof = 3, distributed over ranks.

There is no second implementation of the discretisation. The 1-D state is embedded in a padded
patch of one radial cell, u = 0, whose ghost columns the 2-D boundary rules fill (axis: even; side
wall: extrapolated φ, θ and a reflected v with the slip sign), and the 2-D compiled terms and
analytic Jacobian of :mod:`granpetsc.hydro.stencil` / :mod:`granpetsc.hydro.jacobian` run on it.
On such a patch every radial difference vanishes (u ≡ 0, φ, θ, v the same in the three columns),
so the residual is exactly the axial part of the 2-D one: that of the 2-D model run on a
laterally uniform column with an adiabatic slip side wall (tests/test_kinetic_z.py checks it to
round-off on [2, nz] grids).

The side wall does not exist for a 1-D column (no side losses, no wall friction): a scene may
leave ``walls.side`` out or give ``{model: adiabatic, slip: true}``; anything else is refused at
validation (exit 2), since it would be silently ignored.
"""

import numpy as np
from numba import njit

from granpetsc.config.validate import check_column_z_side_wall
from granpetsc.errors import InputError
from granpetsc.grid import PHI, THETA, V, Grid
from granpetsc.hydro.discretisation import RZDiscretisation
from granpetsc.hydro.model import KineticRZModel
from granpetsc.petsc_options import PETSc

#: the components of the 2-D layout (φ, θ, u, v) that the column stores, in its order
COLUMN_COMPONENTS = [PHI, THETA, V]
#: the same as a tuple, for the compiled copies
_COMPONENTS = tuple(COLUMN_COMPONENTS)
#: the 3×3 neighbours of the 2-D Jacobian blocks in the same radial column: south, self, north
AXIAL_NEIGHBOURS = [1, 4, 7]
#: flat positions in a 2-D block row (row comp, neighbour, col comp) = (4, 9, 4) of the column's
#: entries, in the order (row comp, axial neighbour, col comp) of its 3 × (3·3) block rows
COLUMN_ENTRIES = np.ravel_multi_index(
    np.ix_(COLUMN_COMPONENTS, AXIAL_NEIGHBOURS, COLUMN_COMPONENTS), (4, 9, 4)).ravel()


class ColumnGrid(Grid):
    """Uniform column of ``nz`` cells on [0, height] with the cross-section of a cell of ``radius``.

    A 1-D DMDA in z with dof = 3 (φ, θ, v). It presents the 2-D :class:`Grid` interface of one
    radial cell (``nr = nx = 1``, cell-centre radius R/2, so that the annulus volume 2π r Δr Δz is
    the disc π R² Δz): :meth:`padded_patch` is the (ny + 2, 3, 4) patch of the 2-D layout with
    u = 0 and :meth:`gather_fields` the (nz, 1, 4) natural array, so the 2-D discretisation,
    diagnostics and writers work on it unchanged. :meth:`owned` is the (ny, 1, 3) block of the
    column's own unknowns.
    """

    def __init__(self, comm, nz, radius, height):
        self.comm = comm
        self.nr, self.nz = 1, int(nz)
        self.radius, self.height = float(radius), float(height)
        self.dr = self.radius
        self.dz = self.height / self.nz
        da = PETSc.DMDA().create(
            dim=1, dof=len(COLUMN_COMPONENTS), sizes=(self.nz,), stencil_width=1,
            boundary_type=(PETSc.DM.BoundaryType.NONE,), comm=comm, setup=False)
        da.setFromOptions()
        da.setUp()
        if tuple(da.getSizes()) != (self.nz,) or da.getStencilWidth() != 1:
            raise InputError(
                f"PETSc options changed the column to {da.getSizes()} cells (stencil width "
                f"{da.getStencilWidth()}); the scene's numerics.grid sets it ([{self.nz}]): remove "
                f"-da_grid_x/-da_refine and the like from the command line.", key="numerics.grid")
        for k, name in enumerate(("phi", "theta", "v")):
            da.setFieldName(k, name)
        self.da = da
        (self.ys, self.ye), = da.getRanges()
        (self.gys, self.gye), = da.getGhostRanges()
        self.xs, self.xe, self.gxs, self.gxe = 0, 1, 0, 1   # one radial cell, no neighbours
        self._patch_geometry()

    # ------------------------------------------------------------------ patches
    def padded_patch(self, X):
        """The (ny + 2, 3, 4) padded patch of the 2-D layout: the column in the middle, u = 0,
        the ghost columns (axis, side wall) and rows beyond a wall zero (never written) for the
        caller to fill in a copy. Read-only and reused between calls: copy it to keep or change
        it."""
        self.da.globalToLocal(X, self._local)
        local = self._local.getArray(readonly=True).reshape(-1, len(COLUMN_COMPONENTS))
        _embed_rows(local, self._padded[self._off_y:self._off_y + local.shape[0], 1])
        return self._padded_view

    def jacobian_matrix(self):
        """The column's Jacobian: a 3×3-block (BAIJ) matrix of three blocks a row on the DMDA's
        numbering (PETSc's 1-D DMDA makes only AIJ matrices; ``-dm_mat_type`` does not apply).
        Its assembly and LU are faster than the AIJ one's: 4.5 against 14 µs to set the
        120-cell column, 16 against 26 µs to set, factor and solve (fastest of 2000)."""
        rows = len(COLUMN_COMPONENTS) * self.ny
        J = PETSc.Mat().createBAIJ(size=((rows, None), (rows, None)),
                                   bsize=len(COLUMN_COMPONENTS), nnz=(3, 2), comm=self.comm)
        J.setLGMap(self.da.getLGMap())
        J.setOption(PETSc.Mat.Option.NO_OFF_PROC_ENTRIES, True)
        J.setUp()
        return J

    def owned(self, X, readonly=True):
        """Owned block of ``X`` as an (ny, 1, 3) view (φ, θ, v)."""
        return X.getArray(readonly=readonly).reshape(self.ny, 1, len(COLUMN_COMPONENTS))

    @staticmethod
    def embed(column):
        """(..., 3) column array → (..., 4) array of the 2-D layout with u = 0."""
        if column.shape[-1] != len(COLUMN_COMPONENTS):
            raise ValueError(f"embed takes (..., {len(COLUMN_COMPONENTS)}) column arrays, "
                             f"not {column.shape}")
        out = np.zeros(column.shape[:-1] + (4,))
        _embed_rows(column.reshape(-1, len(COLUMN_COMPONENTS)), out.reshape(-1, 4))
        return out

    def rest_state(self, phi_column, theta):
        """Global Vec at rest: φ = ``phi_column`` (length nz), uniform θ, v = 0."""
        X = self.da.createGlobalVec()
        with X as a:
            x = a.reshape(self.ny, len(COLUMN_COMPONENTS))
            x[:, 0] = np.asarray(phi_column)[self.ys:self.ye]
            x[:, 1] = theta
            x[:, 2] = 0.0
        return X

    def gather_fields(self, X):
        """(nz, 1, 4) natural array of the 2-D layout (u = 0) on rank 0; None elsewhere."""
        if self._to_zero is None:
            self._to_zero = PETSc.Scatter.toZero(X)
        scatter, seq = self._to_zero
        scatter.scatter(X, seq, addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        if self.comm.getRank() != 0:
            return None
        column = seq.getArray(readonly=True).reshape(self.nz, 1, len(COLUMN_COMPONENTS))
        return self.embed(column)


class ColumnDiscretisation(RZDiscretisation):
    """:class:`RZDiscretisation` on a :class:`ColumnGrid`: the 2-D residual and Jacobian of the
    embedded column, restricted to the column's unknowns (φ, θ, v) for PETSc.

    :meth:`residual_arrays` keeps the 2-D layout (ny, 1, 4) (its u row is the algebraic side-wall
    row u = 0, zero for every column state) and accepts Ẋ in either layout. The column has no
    side wall: whatever the side-wall plugin, its ghost velocity is the slip one and its heat
    flux and the flux's linearisation zero (no plugin call), the adiabatic slip wall that scene
    validation asks for. Its Jacobian leaves out the radial momentum equation (u is no unknown).
    """

    solves_radial_momentum = False

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        side = self.boundaries.side
        side.reflection = self.boundaries.reflections[0] = 1.0
        side.zero_flux = True

    def residual_arrays(self, t, X, Xdot_owned, out=None):
        if Xdot_owned.shape[-1] == len(COLUMN_COMPONENTS):
            Xdot_owned = self.grid.embed(Xdot_owned)
        return super().residual_arrays(t, X, Xdot_owned, out=out)

    def ifunction(self, ts, t, X, Xdot, F):
        """PETSc TS IFunction of the column: F ← F(t, X, Ẋ) (φ, θ, v rows)."""
        self.function_evaluations += 1
        full = self.residual_arrays(t, X, self.grid.owned(Xdot))
        with F as f:
            _column_rows(full.reshape(-1, 4), f.reshape(-1, len(COLUMN_COMPONENTS)))

    def ijacobian(self, ts, t, X, Xdot, shift, J, Pmat):
        """PETSc TS IJacobian of the column: the 2-D analytic blocks of the embedded column,
        restricted to its unknowns and its axial neighbours (3 × 3 blocks, 3 a row)."""
        self.jacobian_evaluations += 1
        g = self.grid
        P0 = g.padded_patch(X).copy()
        blocks = self.jacobian_blocks(t, P0, g.embed(g.owned(Xdot)), shift)
        column = np.take(blocks.reshape(g.ny, -1), COLUMN_ENTRIES, axis=1)   # (ny, 3 · 3 · 3)
        L = self._jacobian_layout()
        if "axial_cols" not in L:
            L["axial_cols"] = np.ascontiguousarray(L["cols"][:, AXIAL_NEIGHBOURS])
        Pmat.setValuesBlockedLocalRCV(L["rows"], L["axial_cols"], column,
                                      addv=PETSc.InsertMode.INSERT_VALUES)
        Pmat.assemble()
        if J != Pmat:
            J.assemble()


@njit(cache=True)
def _embed_rows(column, out):
    """Rows (n, 3) of the column's components into rows (n, 4) of the 2-D layout (u left)."""
    for j in range(column.shape[0]):
        for k in range(len(_COMPONENTS)):
            out[j, _COMPONENTS[k]] = column[j, k]


@njit(cache=True)
def _column_rows(full, out):
    """The column's components of rows (n, 4) of the 2-D layout into rows (n, 3)."""
    for j in range(out.shape[0]):
        for k in range(len(_COMPONENTS)):
            out[j, k] = full[j, _COMPONENTS[k]]


class KineticZModel(KineticRZModel):
    """The 1-D column of :class:`KineticRZModel` (scene ``model: kinetic_z``, ``numerics.grid:
    [nz]``): the same scaling, plugins, time stepping, steady solver, diagnostics and outputs."""

    name = "kinetic_z"
    discretisation_class = ColumnDiscretisation

    def make_grid(self, comm):
        """The column of ``numerics.grid`` = [nz] cells under the cell's lid."""
        (nz,) = self.scene.numerics.grid
        return ColumnGrid(comm, nz, self.scene.cell.radius / self.scales.length,
                          self.scene.cell.height / self.scales.length)

    @staticmethod
    def useful_ranks(scene, size):
        """Ranks with at least ``numerics.min_cells_per_rank`` cells each."""
        (nz,) = scene.numerics.grid
        return max(1, min(size, nz // scene.numerics.min_cells_per_rank))

    @staticmethod
    def validate(scene, ranks=1):
        """The column's own checks (besides the scene validation): ``numerics.grid`` = [nz] and a
        side wall that a 1-D column can stand for (adiabatic and slip: no side losses)."""
        check_column_scene(scene)

    @staticmethod
    def memory_estimate(scene, ranks=1):
        """(bytes per rank, what): a block-tridiagonal Jacobian and its LU, the work vectors."""
        (nz,) = scene.numerics.grid
        unknowns = len(COLUMN_COMPONENTS) * nz
        nonzeros = unknowns * len(COLUMN_COMPONENTS) * len(AXIAL_NEIGHBOURS)
        total = nonzeros * 12.0 * 3.0 + unknowns * 8.0 * (40 + scene.numerics.output_phases + 2)
        return total / max(ranks, 1), f"the column of {nz} cells has {unknowns:,} unknowns, which"

    #: summary keys of a column run: it has no side wall (result.h5/xdmf hold the fields on a
    #: 1 × nz r–z grid, u = 0, as the 2-D model's)
    summary_extra = {"side_wall": "none: a laterally uniform 1-D column (no side losses, slip); "
                                  "profiles are those of the whole cross-section"}

    def summary_grid(self):
        """The summary's ``grid``: [nz]."""
        return [self.grid.nz]


def check_column_scene(scene):
    """InputError (exit 2) unless ``scene`` is a valid ``kinetic_z`` column: ``numerics.grid`` =
    [nz] and no side wall but the adiabatic slip one (scene validation checks the same)."""
    grid = tuple(scene.numerics.grid)
    if len(grid) != 1:
        raise InputError(
            f"model kinetic_z is a 1-D column: numerics.grid is [nz] (cells in z), e.g. [120]; got "
            f"{list(grid)}.", key="numerics.grid")
    if "side" in scene.walls:
        check_column_z_side_wall(scene.walls["side"])
