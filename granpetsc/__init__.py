"""granpetsc: kinetic-theory (granular Navier–Stokes) models of vibrofluidized beds on PETSc."""

__version__ = "0.1.0"
