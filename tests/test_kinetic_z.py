"""The 1-D column ``kinetic_z`` against the 2-D model run as a laterally uniform column.

The column solves the axial terms of the r–z discretisation on an embedded one-cell patch
(:mod:`granpetsc.hydro.column`). Checked here, serially and under ``mpiexec -n 2``:

- its residual equals the 2-D residual of the laterally uniform column ([2, nz], side wall
  adiabatic and slip) on the same state to round-off, every term (Dufour, ζ_U, a shaking frame);
  its Jacobian matches finite differences of its residual;
- the steady PEPT column (lid at 60 d and at 16 d) and a vibrating 38.2 Hz column agree with the 2-D model
  to solver tolerance, with the same grain count to round-off;
- the hydrostatic rest state stays at rest to round-off; 1 and all ranks agree to 1e-10 with a
  fixed step; scene validation of the column's grid and side wall.

The 2nd-order convergence of the column on a manufactured solution is in
tests/test_kinetic_z_mms.py.
"""

import copy

import numpy as np
import pytest

from conftest import SCENE_38HZ, shared_dir
from granpetsc.config import scene_from_dict
from granpetsc.errors import InputError
from granpetsc.grid import PHI, THETA, U, V
from granpetsc.hydro.column import COLUMN_COMPONENTS, KineticZModel
from granpetsc.hydro.model import KineticRZModel
from granpetsc.hydro.output import gather_owned

from verification_helpers import bcast, petsc_options, set_owned, still_cell_scene

#: the PEPT bed (thesis §3.6) as a column: Richman base, lid at 60 d (configs/column_1d_steady.yaml)
PEPT_COLUMN = {
    "model": "kinetic_z",
    "grains": {"count": 700, "diameter": 5.0e-3, "density": 2500.0, "restitution": 0.91},
    "cell": {"radius": 70.0e-3, "height": "60d"},
    "walls": {"base": {"model": "richman", "restitution": 0.91, "rms_velocity": 0.341},
              "lid": {"model": "adiabatic"}},
    "forcing": {"model": "none"},
    "closure": {"model": "jenkins_richman"},
    "numerics": {"grid": [120], "cycles": 60, "min_cycles": 4, "periodic_tol": 1e-4,
                 "initial_temperature": 0.05},
}
SIDE = {"model": "adiabatic", "slip": True}
#: a fixed step (scaled time): no step-size feedback from round-off
FIXED_STEP = {"ts_adapt_type": "none", "ts_dt": 0.03}


def vibrating_column():
    """The 38.2 Hz smoke cell (Jenkins–Louge base) as a column of 16 cells, two cycles."""
    d = copy.deepcopy(SCENE_38HZ)
    d["model"] = "kinetic_z"
    del d["walls"]["side"]
    d["numerics"] = {"grid": [16], "cycles": 2, "min_cycles": 2, "output_phases": 4}
    return d


def as_2d(d, nr=2):
    """The 2-D scene of column scene ``d``: ``nr`` radial cells, an adiabatic slip side wall."""
    d = copy.deepcopy(d)
    d["model"] = "kinetic_rz"
    d["walls"]["side"] = dict(SIDE)
    d["numerics"]["grid"] = [nr, d["numerics"]["grid"][0]]
    return d


def run(cls, d, tmp_path, name, options=None):
    """Run scene mapping ``d`` with model ``cls`` in-process on every rank, PETSc ``options`` set
    for the run only; returns (model, summary)."""
    with petsc_options(options):
        model = cls(scene_from_dict(d))
        summary = model.run(str(shared_dir(tmp_path, name)))
    return model, summary


def natural(model, owned):
    """Natural-order (nz, nr, 4) array on every rank of an owned array (the model's layout, or
    the 2-D one)."""
    if model.name == "kinetic_z" and owned.shape[-1] == 4:
        owned = np.ascontiguousarray(owned[..., COLUMN_COMPONENTS])
    return bcast(gather_owned(model, owned))


def set_state(model, vec, values):
    """Owned block of global ``vec`` ← ``values`` (ny, nx, 4) in the 2-D layout."""
    if model.name == "kinetic_z":
        model.grid.owned(vec, readonly=False)[...] = values[..., COLUMN_COMPONENTS]
    else:
        set_owned(model.grid, vec, *(values[..., c] for c in (PHI, THETA, U, V)))


# ------------------------------------------------------------------------------ residual
def column_state(z_centre, z_north, height):
    """A smooth, non-trivial column state and rate: φ, θ at centres, v on north faces (v = 0 on
    the lid), in the 2-D layout (..., 4)."""
    zc, zn = z_centre / height, z_north / height
    X = np.zeros(zc.shape + (4,))
    X[..., PHI] = 0.3 * np.exp(-2.0 * zc) + 0.02
    X[..., THETA] = 0.8 + 0.5 * zc - 0.3 * zc ** 2
    X[..., V] = 0.2 * np.sin(np.pi * zn) * (1.0 - 0.5 * zn)
    rate = np.zeros_like(X)
    rate[..., PHI] = 0.1 * np.cos(3.0 * zc)
    rate[..., THETA] = -0.2 * zc
    rate[..., V] = 0.05 * np.sin(2.0 * np.pi * zn)
    return X, rate


@pytest.mark.parametrize("closure", ["jenkins_richman", "garzo_dufty"])
def test_residual_equals_2d_residual_of_uniform_column(closure):
    """F of the column = F of the 2-D model on [2, nz] (both columns) for the same laterally
    uniform state and rate, in a shaking frame, to round-off; the 2-D radial rows vanish."""
    d = vibrating_column()
    d["closure"] = {"model": closure}
    d["numerics"]["grid"] = [24]
    one, two = KineticZModel(scene_from_dict(d)), KineticRZModel(scene_from_dict(as_2d(d)))
    t = 0.37  # scaled time: the frame acceleration is not zero
    residuals = []
    for model in (one, two):
        g = model.grid
        X = g.da.createGlobalVec()
        Xdot = g.da.createGlobalVec()
        zc = np.broadcast_to(g.z_centre[1:-1, None], (g.ny, g.nx))
        zn = np.broadcast_to(g.z_north[1:-1, None], (g.ny, g.nx))
        state, rate = column_state(zc, zn, g.height)
        if g.bounds.lid:
            state[-1, :, V] = rate[-1, :, V] = 0.0
        for vec, values in ((X, state), (Xdot, rate)):
            set_state(model, vec, values)
        F = model.disc.residual_arrays(t, X, g.owned(Xdot))
        residuals.append(natural(model, F))
    f1, f2 = residuals
    assert f1.shape == (24, 1, 4) and f2.shape == (24, 2, 4)
    for c in (PHI, THETA, V):
        scale = np.max(np.abs(f2[..., c]))
        for i in range(2):
            assert np.max(np.abs(f2[:, i, c] - f1[:, 0, c])) <= 1e-12 * scale, (c, i)
    assert np.max(np.abs(f2[..., U])) <= 1e-13 * np.max(np.abs(f2[..., V]))


def test_jacobian_matches_finite_differences():
    """The column's assembled Jacobian dF/dX + shift dF/dẊ against central differences of its
    residual (PETSc Vecs, any rank count)."""
    from petsc4py import PETSc

    d = vibrating_column()
    d["closure"] = {"model": "garzo_dufty"}
    model = KineticZModel(scene_from_dict(d))
    g, disc = model.grid, model.disc
    X, Xdot, F, Fp, Fm, W, JW = (g.da.createGlobalVec() for _ in range(7))
    state, rate = column_state(g.z_centre[1:-1, None], g.z_north[1:-1, None], g.height)
    if g.bounds.lid:
        state[-1, :, V] = 0.0
    set_state(model, X, state)
    set_state(model, Xdot, rate)
    W.setRandom(PETSc.Random().create(g.comm))
    t, shift = 0.37, 150.0
    J = g.da.createMatrix()
    disc.ifunction(None, t, X, Xdot, F)
    disc.ijacobian(None, t, X, Xdot, shift, J, J)
    J.mult(W, JW)
    eps = 1e-6
    for sign, out in ((1.0, Fp), (-1.0, Fm)):
        Xs, Xds = X.copy(), Xdot.copy()
        Xs.axpy(sign * eps, W)
        Xds.axpy(sign * eps * shift, W)
        disc.ifunction(None, t, Xs, Xds, out)
    Fp.axpy(-1.0, Fm)
    Fp.scale(0.5 / eps)
    Fp.axpy(-1.0, JW)
    assert Fp.norm() <= 1e-5 * JW.norm()


@pytest.mark.parametrize("nz", [6, 24])
def test_block_matrix_equals_the_dmdas(nz):
    """The column's 3×3-block (BAIJ) Jacobian (``ColumnGrid.jacobian_matrix``, what the runs
    use) holds the entries the DMDA's AIJ matrix gets from the same ijacobian, exactly, without
    a new allocation (its preallocation suffices on any rank layout: 6 cells on 2 ranks give
    3 a rank), and again after a second assembly."""
    from petsc4py import PETSc

    d = vibrating_column()
    d["numerics"]["grid"] = [nz]
    model = KineticZModel(scene_from_dict(d))
    g, disc = model.grid, model.disc
    X, Xdot = g.da.createGlobalVec(), g.da.createGlobalVec()
    state, rate = column_state(g.z_centre[1:-1, None], g.z_north[1:-1, None], g.height)
    if g.bounds.lid:
        state[-1, :, V] = 0.0
    set_state(model, X, state)
    set_state(model, Xdot, rate)
    aij, baij = g.da.createMatrix(), g.jacobian_matrix()
    assert baij.getType().endswith("baij") and baij.getBlockSize() == 3
    baij.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
    for shift in (150.0, 3.0):
        for J in (aij, baij):
            disc.ijacobian(None, 0.37, X, Xdot, shift, J, J)
        dense = [J.copy() for J in (aij, baij)]
        for J in dense:
            J.convert("dense")
        assert np.array_equal(dense[0].getDenseArray(), dense[1].getDenseArray())
        assert baij.getInfo()["nz_used"] == aij.getInfo()["nz_used"]


# -------------------------------------------------------------------------- whole runs
@pytest.mark.parametrize("height,nz", [("60d", 120), ("16d", 32)])
def test_steady_pept_column_equals_2d(tmp_path, height, nz):
    """The steady PEPT column under a lid at 60 d and at 16 d (the same Δz): profiles, base
    values and flux of [nz] = those of [2, nz] to the steady solver's tolerance; grain count to
    round-off."""
    d = copy.deepcopy(PEPT_COLUMN)
    d["cell"]["height"], d["numerics"]["grid"] = height, [nz]
    one, s1 = run(KineticZModel, d, tmp_path, "z")
    two, s2 = run(KineticRZModel, as_2d(d), tmp_path, "rz")
    assert s1["status"] == s2["status"] == "steady"
    assert s1["model"] == "kinetic_z" and s1["grid"] == [nz] and s2["grid"] == [2, nz]
    for key in ("T_star", "phi"):
        a, b = np.array(s1["profiles"][key]), np.array(s2["profiles"][key])
        diff = np.max(np.abs(a - b)) / np.max(np.abs(b))
        print(f"steady PEPT column, lid {height}, {key}: max rel. difference {diff:.2e}")
        assert diff <= 1e-7, key
    for key in ("T_star", "phi", "heat_flux"):
        assert s1["base"][key] == pytest.approx(s2["base"][key], rel=1e-7), key
    assert s1["grains"]["relative_drift"] <= 1e-11
    assert set(s2) - set(s1) == set()     # the same summary keys (and the column's own)


def test_vibrating_column_equals_2d_with_fixed_step(tmp_path):
    """Two cycles of the 38.2 Hz column with a fixed step: cycle-averaged and final φ, θ, v of
    [16] equal those of [2, 16] to Newton tolerance; the grain count holds to round-off."""
    d = vibrating_column()
    d["numerics"]["periodic_acceleration"] = "none"
    opts = dict(FIXED_STEP, snes_rtol=1e-10, snes_atol=1e-13)
    one, s1 = run(KineticZModel, d, tmp_path, "z", opts)
    two, s2 = run(KineticRZModel, as_2d(d), tmp_path, "rz", opts)
    assert s1["steps"] == s2["steps"] and s1["cycles_run"] == s2["cycles_run"] == 2
    a = natural(one, one.simulation.tracker.last_cycle["average"])
    b = natural(two, two.simulation.tracker.last_cycle["average"])
    for c in (PHI, THETA, V):
        for i in range(2):
            diff = np.max(np.abs(a[:, 0, c] - b[:, i, c])) / np.max(np.abs(b[..., c]))
            print(f"vibrating column, component {c}, 2-D column {i}: max rel. difference {diff:.2e}")
            assert diff <= 1e-8, c
    for key in ("T_star", "phi", "heat_flux"):
        assert s1["base"][key] == pytest.approx(s2["base"][key], rel=1e-8), key
    assert s1["grains"]["relative_drift"] <= 1e-12
    assert s1["energy_budget"]["imbalance_rel"] == pytest.approx(
        s2["energy_budget"]["imbalance_rel"], rel=1e-4, abs=1e-8)


def test_hydrostatic_column_stays_at_rest():
    """Elastic grains in a static column from hydrostatic_state(): after 5 √(d/g) of the real TS
    set-up, v = 0 and φ, θ unchanged to round-off; the grain count exact."""
    d = still_cell_scene(count=400, radius_d=5, height_d=16, theta_star=1.0, grid=(48,),
                         phi_floor=1e-14)
    d["model"] = "kinetic_z"
    del d["walls"]["side"]
    model = KineticZModel(scene_from_dict(d))
    g = model.grid
    X = model.hydrostatic_state()
    before = bcast(g.gather_fields(X))
    with petsc_options():
        ts = model.integrate(X, 5.0)
    after = bcast(g.gather_fields(X))
    assert bcast(ts.getStepNumber()) > 5
    assert np.max(np.abs(after[..., V])) <= 1e-12
    assert np.max(np.abs(after[..., PHI] / before[..., PHI] - 1.0)) <= 1e-11
    assert np.max(np.abs(after[..., THETA] - before[..., THETA])) <= 1e-11
    volume = lambda f: np.sum(f[..., PHI]) * g.dz * np.pi * g.radius ** 2  # noqa: E731
    assert volume(after) == pytest.approx(400 * np.pi / 6.0, rel=1e-12, abs=0.0)
    assert volume(before) == pytest.approx(volume(after), rel=1e-12, abs=0.0)


def cycle_average_on(comm, d, outdir):
    """Natural-order cycle average of the last cycle of column scene ``d`` run on ``comm``
    (rank 0 of ``comm``; None elsewhere)."""
    model = KineticZModel(scene_from_dict(d), comm=comm)
    model.run(outdir)
    return gather_owned(model, model.simulation.tracker.last_cycle["average"])


def test_one_and_all_ranks_agree_with_a_fixed_step(tmp_path):
    """The column decomposed over every rank of COMM_WORLD equals the one-rank column to 1e-10
    (cycle average of one cycle, fixed step)."""
    from petsc4py import PETSc

    d = vibrating_column()
    d["numerics"].update(cycles=1, min_cycles=1)
    rank = PETSc.COMM_WORLD.getRank()
    with petsc_options(FIXED_STEP):
        everyone = cycle_average_on(PETSc.COMM_WORLD, d, str(shared_dir(tmp_path, "all")))
        alone = cycle_average_on(PETSc.COMM_SELF, d, str(tmp_path)) if rank == 0 else None
        PETSc.COMM_WORLD.barrier()
    everyone, alone = bcast(everyone), bcast(alone)
    assert np.max(np.abs(everyone - alone)) <= 1e-10 * np.max(np.abs(alone))


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize("mutate, key, words", [
    (lambda d: d["numerics"].update(grid=[2, 120]), "numerics.grid", "[nz]"),
    (lambda d: d["numerics"].update(grid=[1]), "numerics.grid", "[nz]"),
    (lambda d: d["walls"].update(side={"model": "jenkins_louge", "restitution": 0.6}),
     "walls.side", "no side wall"),
    (lambda d: d["walls"].update(side={"model": "adiabatic"}), "walls.side", "slip: true"),
])
def test_invalid_column_scenes_name_the_key(mutate, key, words):
    d = copy.deepcopy(PEPT_COLUMN)
    mutate(d)
    with pytest.raises(InputError) as info:
        scene_from_dict(d)
    assert info.value.key == key and words in str(info.value)


def test_column_scene_defaults():
    """No side wall given: the adiabatic slip wall; no grid given: the default grid's nz."""
    d = copy.deepcopy(PEPT_COLUMN)
    del d["numerics"]["grid"]
    scene = scene_from_dict(d)
    assert scene.numerics.grid == (64,)
    assert scene.walls["side"].name == "adiabatic" and scene.walls["side"].params["slip"] is True
    d["walls"]["side"] = dict(SIDE)
    assert scene_from_dict(d) == scene
    assert scene_from_dict(scene.to_dict()) == scene
    KineticZModel.validate(scene)
