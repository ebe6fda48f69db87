"""``granpetsc plot RUN_DIR | SWEEP_DIR [--what ...] [--phase K] [--y NAME] [-o FILE.png]``."""

from __future__ import annotations

from pathlib import Path

from granpetsc.errors import InputError

WHATS = ("all", "profiles", "fields", "timeseries", "velocity_distributions", "sweep")


def add_parser(sub, parser_class):
    p = sub.add_parser(
        "plot", help="plot a run or a sweep",
        description="Draw from RUN_DIR/result.h5 and summary.json: T*(z*) and phi(z*) profiles "
        "(cycle-averaged and at each phase), r-z maps of phi, T*, velocity arrows and vorticity at "
        "a phase, time series of grain count and energy, the DEM's velocity distributions with "
        "their Gaussian fits. For a sweep directory: the swept scalar "
        "--y against its parameters (a line for one axis, a map for two). Without -o the PNGs go "
        "into the directory (plot_<what>.png).")
    p.add_argument("directory", metavar="RUN_DIR", help="a run's OUTDIR, or a sweep directory")
    p.add_argument("--what", choices=WHATS, default=None,
                   help="which figure (default: all for a run, sweep for a sweep directory)")
    p.add_argument("--phase", type=int, metavar="K", help="phase index for --what fields (default 0)")
    p.add_argument("--y", metavar="NAME", help="sweep: the table column to plot (e.g. base.T_star)")
    p.add_argument("-o", "--output", metavar="FILE.png", help="the PNG to write (one figure)")
    return p


def main(args, out=print) -> int:
    from . import figures

    directory = Path(args.directory)
    if not directory.is_dir():
        raise InputError(f"{str(directory)!r} is not a directory. Give a run's OUTDIR or a sweep "
                         "directory.")
    is_sweep = (directory / "sweep.json").is_file()
    what = args.what or ("sweep" if is_sweep else "all")
    if what == "sweep":
        if not is_sweep:
            raise InputError(f"--what sweep needs a sweep directory; {str(directory)!r} has no sweep.json.")
        written = [figures.sweep(directory, args.output, y=args.y)]
    elif what == "all":
        if args.output:
            raise InputError("-o names one PNG: choose one figure with --what profiles|fields|timeseries.")
        written, problems = [], []
        for draw in (figures.profiles, lambda d: figures.fields(d, phase=args.phase),
                     figures.timeseries, figures.velocity_distributions):
            try:  # the figures that apply to this model's result
                written.append(draw(directory))
            except InputError as exc:
                problems.append(exc)
        if not written:
            raise problems[0]
    elif what == "fields":
        written = [figures.fields(directory, args.output, phase=args.phase)]
    else:
        written = [getattr(figures, what)(directory, args.output)]
    for path in written:
        out(f"wrote {path}")
    return 0
