"""Figures of runs and sweeps (``granpetsc plot``); see :mod:`granpetsc.plot.figures`.

Importing this package imports neither matplotlib nor h5py: :func:`default_plots` does, when called.
"""


def default_plots(run_dir):
    """Write the default PNGs of a finished run into ``run_dir``; returns their paths."""
    from .figures import default_plots as _default_plots

    return _default_plots(run_dir)


def run_default_plots(scene, outdir):
    """After a run: :func:`default_plots` unless the scene says ``output.plots: false``.  A
    failure is a warning in run.log, never a failed run."""
    import logging

    if not getattr(scene.output, "plots", True):
        return []
    try:
        return default_plots(outdir)
    except Exception as exc:  # noqa: BLE001 - plotting must never fail a finished run
        logging.getLogger("granpetsc").warning("default plots not written: %s: %s",
                                               type(exc).__name__, exc)
        return []


def remove_default_plots(outdir):
    """Delete the default PNGs a previous run left in ``outdir`` (for ``--overwrite``: a run that
    then fails must not leave another run's figures beside its own files)."""
    import contextlib
    from pathlib import Path

    from .figures import DEFAULT_PLOTS

    for name in DEFAULT_PLOTS.values():
        with contextlib.suppress(FileNotFoundError):
            (Path(outdir) / name).unlink()
