"""Simulation: how a model is run (DESIGN §2, Model vs Simulation).

:mod:`~granpetsc.simulation.record`: the run record and the one builder of summary.json and
result.h5 that every model uses; :mod:`~granpetsc.simulation.stop`: the stop criteria;
:mod:`~granpetsc.simulation.continuum`: the time loop, callbacks and checkpoints of the
continuum models.
"""
