"""granpetsc_dem: the thesis's soft-sphere DEM (Kuwabara–Kono normal force, Eq. 5.1) as a
``granpetsc.models`` plugin, decomposed with mpi4py; kernels compiled with numba (DESIGN §9)."""
