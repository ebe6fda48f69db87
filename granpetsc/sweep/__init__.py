"""Parameter sweeps (``granpetsc sweep``): :mod:`.spec` (sweep file -> points), :mod:`.state`
(what a sweep directory holds), :mod:`.runner` (local jobs, MPI groups, SLURM), :mod:`.collect`
(table.csv, sweep.nc, status)."""
