"""The r–z staggered (MAC) grid packed into one PETSc DMDA with dof = 4.

Layout (DESIGN §5): cell (i, j) has centre r_i = (i + ½)Δr, z_j = (j + ½)Δz and holds
``PHI`` (packing fraction) and ``THETA`` (granular temperature) at its centre, ``U`` (radial
velocity) on its east face r = (i + 1)Δr and ``V`` (axial velocity) on its north face z = (j + 1)Δz.
The axis face r = 0 and the base face z = 0 are not stored (u = 0, v = 0 there); the stored east
face of the last column is the side wall and the stored north face of the last row is the lid,
both carried as algebraic unknowns held at zero.

Local work is done on *padded patches*: the owned block plus exactly one layer of neighbours on
every side, shape (ny + 2, nx + 2) per component, z first. Neighbour layers on interior sides come
from the DMDA ghost exchange; those beyond a physical boundary are left for the discretisation to
fill from its boundary conditions.
"""

from dataclasses import dataclass

import numpy as np

from granpetsc.errors import InputError
from granpetsc.petsc_options import PETSc

PHI, THETA, U, V = 0, 1, 2, 3
COMPONENTS = ("phi", "theta", "u", "v")


@dataclass(frozen=True)
class PatchBounds:
    """Which physical boundaries the owned block of this rank touches."""

    axis: bool
    side: bool
    base: bool
    lid: bool


class Grid:
    """Uniform r–z grid of ``nr`` × ``nz`` cells on [0, radius] × [0, height] (any consistent units)."""

    def __init__(self, comm, nr, nz, radius, height):
        self.comm = comm
        self.nr, self.nz = int(nr), int(nz)
        self.radius, self.height = float(radius), float(height)
        self.dr = self.radius / self.nr
        self.dz = self.height / self.nz
        da = PETSc.DMDA().create(
            dim=2, dof=4, sizes=(self.nr, self.nz), stencil_type=PETSc.DMDA.StencilType.BOX,
            stencil_width=1, boundary_type=(PETSc.DM.BoundaryType.NONE,) * 2, comm=comm, setup=False)
        da.setMatType(PETSc.Mat.Type.BAIJ)  # 4×4 blocks: faster assembly and LU than AIJ
        da.setFromOptions()
        da.setUp()
        if tuple(da.getSizes()) != (self.nr, self.nz) or da.getDof() != 4 or da.getStencilWidth() != 1:
            raise InputError(
                f"PETSc options changed the grid to {'x'.join(map(str, da.getSizes()))} cells (dof "
                f"{da.getDof()}, stencil width {da.getStencilWidth()}); the scene's numerics.grid "
                f"sets it ({self.nr}x{self.nz}): remove -da_grid_x/-da_grid_y/-da_refine and the "
                f"like from the command line and set numerics.grid instead (e.g. --set "
                f"numerics.grid=[16,64]).", key="numerics.grid")
        for k, name in enumerate(COMPONENTS):
            da.setFieldName(k, name)
        self.da = da
        (self.xs, self.xe), (self.ys, self.ye) = da.getRanges()
        (self.gxs, self.gxe), (self.gys, self.gye) = da.getGhostRanges()
        self._patch_geometry()

    def _patch_geometry(self):
        """Owned sizes, boundary flags, padded coordinates and work arrays of the owned block
        from the ranges (xs, xe, ys, ye) and ghost ranges (gxs, gxe, gys, gye)."""
        self.nx, self.ny = self.xe - self.xs, self.ye - self.ys
        self.bounds = PatchBounds(axis=self.xs == 0, side=self.xe == self.nr,
                                  base=self.ys == 0, lid=self.ye == self.nz)
        ip = np.arange(self.xs - 1, self.xe + 1, dtype=float)
        jp = np.arange(self.ys - 1, self.ye + 1, dtype=float)
        self.r_centre = (ip + 0.5) * self.dr
        self.r_east = (ip + 1.0) * self.dr
        self.z_centre = (jp + 0.5) * self.dz
        self.z_north = (jp + 1.0) * self.dz
        self._local = self.da.createLocalVec()
        self._padded = np.zeros((self.ny + 2, self.nx + 2, 4))
        #: what :meth:`padded_patch` hands out: a read-only view of the buffer it fills
        self._padded_view = self._padded.view()
        self._padded_view.flags.writeable = False
        self._off_y = self.gys - (self.ys - 1)
        self._off_x = self.gxs - (self.xs - 1)
        self._to_zero = None
        self._cell_volumes = None

    # ------------------------------------------------------------------ patches
    def padded_patch(self, X):
        """Owned block of global vector ``X`` plus one neighbour layer: array (ny+2, nx+2, 4).

        Entries beyond a physical boundary are zero (never written); the caller fills them in a
        copy. The array is read-only and reused between calls: copy it to keep or change it.
        """
        self.da.globalToLocal(X, self._local)
        gny, gnx = self.gye - self.gys, self.gxe - self.gxs
        local = self._local.getArray(readonly=True).reshape(gny, gnx, 4)
        self._padded[self._off_y:self._off_y + gny, self._off_x:self._off_x + gnx] = local
        return self._padded_view

    def jacobian_matrix(self):
        """The DMDA's (block) matrix for the model's Jacobian. Every rank sets its own rows
        only, so assembly skips the off-process exchange (on 128 × 512, 2 ranks: 0.2 ms
        instead of 0.7–5.7 ms an assembly)."""
        J = self.da.createMatrix()
        J.setOption(PETSc.Mat.Option.NO_OFF_PROC_ENTRIES, True)
        return J

    def owned(self, X, readonly=True):
        """Owned block of global vector ``X`` as an (ny, nx, 4) view."""
        return X.getArray(readonly=readonly).reshape(self.ny, self.nx, 4)

    def rest_state(self, phi_column, theta):
        """Global Vec at rest: φ = ``phi_column`` (length nz) in every column, uniform θ,
        u = v = 0."""
        X = self.da.createGlobalVec()
        with X as a:
            x = a.reshape(self.ny, self.nx, 4)
            x[..., PHI] = np.asarray(phi_column)[self.ys:self.ye, None]
            x[..., THETA] = theta
            x[..., U] = 0.0
            x[..., V] = 0.0
        return X

    # --------------------------------------------------------------- geometry
    def cell_volumes(self):
        """Owned cell volumes 2π r_i Δr Δz (exact annulus volumes), shape (ny, nx), contiguous
        and read-only (made once)."""
        volumes = self._cell_volumes
        if volumes is None:
            r = self.r_centre[1:-1]
            volumes = np.ascontiguousarray(np.broadcast_to(2.0 * np.pi * r * self.dr * self.dz,
                                                           (self.ny, self.nx)))
            volumes.flags.writeable = False
            self._cell_volumes = volumes
        return volumes

    def global_r(self):
        """Cell-centre radii of the whole grid, length nr."""
        return (np.arange(self.nr) + 0.5) * self.dr

    def global_z(self):
        """Cell-centre heights of the whole grid, length nz."""
        return (np.arange(self.nz) + 0.5) * self.dz

    def owned_coordinates(self):
        """(R, Z) cell-centre coordinates of the owned block, each (ny, nx)."""
        return np.meshgrid(self.r_centre[1:-1], self.z_centre[1:-1])

    # ------------------------------------------------------------- reductions
    def sum(self, value):
        """Global sum over ranks of a rank-local float."""
        return self.comm.tompi4py().allreduce(float(value))

    def gather_fields(self, X):
        """All four components of ``X`` in natural order on rank 0 as (nz, nr, 4); None elsewhere.

        The result is independent of the rank count (used for output and rank comparisons).
        """
        natural = self.da.createNaturalVec()
        self.da.globalToNatural(X, natural)
        if self._to_zero is None:
            self._to_zero = PETSc.Scatter.toZero(natural)
        scatter, seq = self._to_zero
        scatter.scatter(natural, seq, addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        natural.destroy()
        if self.comm.getRank() != 0:
            return None
        return seq.getArray(readonly=True).reshape(self.nz, self.nr, 4).copy()
