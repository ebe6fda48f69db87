"""The ``granpetsc`` command: run | check | sweep | plot | plugins | doctor, and the commands plugins add
(DESIGN §11).

Exit codes: 0 success, 1 missing dependency or internal error, 2 invalid input (nothing written),
3 solver failure (or out of memory during the run), 4 truncated by a PETSc option, 130/143
interrupted by SIGINT/SIGTERM (the model's state written, see :mod:`granpetsc.io.interrupt`);
``run --resume`` continues from OUTDIR/checkpoint.h5 (:mod:`granpetsc.hydro.checkpoint`).  ``check`` makes every check ``run``
makes before it writes anything (:mod:`granpetsc.config.preflight`).  Errors are one paragraph on
stderr from rank 0; set
``GRANPETSC_DEBUG=1`` for a traceback.  Only the standard library is imported at module level so
that a missing dependency is reported, not raised.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
import traceback
from pathlib import Path

from granpetsc import __version__
from granpetsc.errors import EXIT_TRUNCATED, GranpetscError, InputError, Interrupted, SolverError

PROG = "granpetsc"
#: Entry-point group of the subcommands plugins add (e.g. the DEM's dem-restitution).
COMMAND_GROUP = "granpetsc.commands"
#: Python modules granpetsc needs from Debian; an ImportError of one of them prints the doctor advice.
DEPENDENCIES = ("numpy", "yaml", "mpi4py", "petsc4py", "h5py")

log = logging.getLogger("granpetsc")


class _Exit(Exception):
    """argparse wanted to exit (``--help``, ``--version``) with ``status``."""

    def __init__(self, status):
        super().__init__(status)
        self.status = status


class _Parser(argparse.ArgumentParser):
    """ArgumentParser that reports usage errors as InputError instead of exiting."""

    def error(self, message):
        raise InputError(f"{message}. Usage: {self.format_usage().strip().removeprefix('usage: ')}")

    def exit(self, status=0, message=None):
        if message:
            _print(message.rstrip(), err=bool(status))
        raise _Exit(status)


class _State:
    """Rank of this process: from the MPI launcher's environment until MPI is imported."""

    rank = 0


def _env_rank() -> int:
    for var in ("OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK", "MV2_COMM_WORLD_RANK"):
        value = os.environ.get(var)
        if value and value.isdigit():
            return int(value)
    return 0


def _print(text: str, err: bool = False) -> None:
    """Print on rank 0 only."""
    if _State.rank == 0:
        stream = sys.stderr if err else sys.stdout
        print(text, file=stream, flush=True)


def _error(text: str) -> None:
    _print(f"{PROG}: error: {text}", err=True)


def _debug() -> bool:
    return os.environ.get("GRANPETSC_DEBUG", "").strip() not in ("", "0", "false", "no")


def _missing_dependency(exc: ImportError) -> str | None:
    name = (exc.name or "").split(".")[0]
    return name if name in DEPENDENCIES else None


def _dependency_advice(names) -> str:
    from granpetsc.doctor import missing_advice

    return missing_advice(list(names))


def build_parser(command=None) -> argparse.ArgumentParser:
    """The argument parser of ``granpetsc`` (with the arguments of plugin command ``command``)."""
    parser = _Parser(prog=PROG, description="Kinetic-theory simulations of vibrofluidized granular beds.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    run = sub.add_parser(
        "run",
        help="run a scene",
        description="Run SCENE.yaml; writes OUTDIR/result.h5, summary.json, scene.yaml and run.log. "
        "OUTDIR is locked while the run lasts; one holding another run's files is refused unless "
        "--overwrite. SIGINT/SIGTERM save the model's state (if it can) and exit 130/143; "
        "--resume continues from OUTDIR/checkpoint.h5. "
        "Any other option starting with '-' (e.g. -ts_type bdf -snes_monitor) is passed to PETSc and "
        "overrides numerics.petsc in the scene.",
    )
    run.add_argument("scene", metavar="SCENE.yaml", help="scene file")
    run.add_argument("-o", "--outdir", help="output directory (default out/<scene file stem>)")
    run.add_argument("--overwrite", action="store_true",
                     help="delete the files of a previous run in OUTDIR first (else the run is refused)")
    run.add_argument("--resume", action="store_true",
                     help="continue the run of this scene whose checkpoint.h5 is in OUTDIR (written "
                     "every drive cycle and on SIGINT/SIGTERM); refused for another scene's")
    add_set_option(run)

    check = sub.add_parser(
        "check", help="validate a scene and print a summary",
        description="Validate SCENE.yaml with every check `run` makes before it writes anything "
        "(PETSc options as for run are checked too); writes nothing.")
    check.add_argument("scene", metavar="SCENE.yaml", help="scene file")
    add_set_option(check)
    check.add_argument("--dump", action="store_true", help="also print the fully resolved scene as YAML")

    sub.add_parser("plugins", help="list installed plugins", description="List every installed plugin.")
    sub.add_parser("doctor", help="check the installation", description="Check that the dependencies import.")
    from granpetsc.plot.cli import add_parser as add_plot_parser
    from granpetsc.sweep.cli import add_parser as add_sweep_parser

    add_sweep_parser(sub, _Parser)
    add_plot_parser(sub, _Parser)
    _add_plugin_commands(sub, command)
    return parser


def _add_plugin_commands(sub, command):
    """Subcommands plugins declare (entry-point group ``granpetsc.commands``): only the one
    being run, ``command``, is imported; the others are listed by name."""
    from granpetsc import plugins

    for name, entry in plugins.available(COMMAND_GROUP).items():
        if name in sub.choices:
            continue
        if name != command:
            sub.add_parser(name, help=f"(from the plugin {entry.value.split(':')[0]})")
            continue
        cmd = plugins.load(COMMAND_GROUP, name)
        p = sub.add_parser(name, help=cmd.help, description=cmd.description)
        cmd.add_arguments(p)
        p.set_defaults(plugin_command=cmd)


def add_set_option(p):
    """Add the ``--set KEY.PATH=VALUE`` scene override option to parser ``p``."""
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        help="override a scene value, e.g. --set numerics.grid=[8,32] --set walls.base.restitution=0.7",
    )


def main(argv=None) -> int:
    """Entry point of the ``granpetsc`` console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    _State.rank = _env_rank()
    try:
        petsc_args = []
        if argv and argv[0] in ("run", "check"):
            from granpetsc.petsc_options import CHECK_OPTIONS, RUN_OPTIONS, split_petsc_args

            own, petsc_args = split_petsc_args(
                argv[1:], RUN_OPTIONS if argv[0] == "run" else CHECK_OPTIONS)
            argv = [argv[0], *own]
        try:
            args = build_parser(argv[0] if argv else None).parse_args(argv)
        except _Exit as exc:
            return exc.status
        if args.command == "run":
            return cmd_run(args, petsc_args)
        if args.command == "check":
            return cmd_check(args, petsc_args)
        if args.command == "plugins":
            return cmd_plugins(args)
        if getattr(args, "plugin_command", None) is not None:
            return args.plugin_command.run(args, _print)
        if args.command in ("sweep", "plot"):
            from importlib import import_module

            return import_module(f"granpetsc.{args.command}.cli").main(args)
        if args.command == "doctor":
            import io

            from granpetsc.doctor import run_doctor

            return run_doctor(sys.stdout if _State.rank == 0 else io.StringIO())
        raise InputError(f"unknown command {args.command!r}")
    except Interrupted as exc:
        return _interrupted(exc)
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except BrokenPipeError:
        # the reader of our output went away (e.g. `granpetsc check --dump | head`): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except InputError as exc:
        _report(exc)
        return exc.exit_code
    except SolverError as exc:
        _report(exc, prefix="the solver failed: ")
        return exc.exit_code
    except GranpetscError as exc:
        _report(exc)
        return exc.exit_code
    except ImportError as exc:
        name = _missing_dependency(exc)
        if name is None:
            return _internal_error(exc)
        if _debug():
            traceback.print_exc()
        _error(_dependency_advice([name]))
        return 1
    except Exception as exc:
        return _internal_error(exc)


def _report(exc, prefix="") -> None:
    if _debug():
        traceback.print_exc()
    _error(f"{prefix}{exc}")


def _internal_error(exc) -> int:
    """A bug: print on whichever rank hit it; abort the other ranks of a parallel run."""
    if _debug():
        traceback.print_exc()
    rank = _State.rank
    where = f" on rank {rank}" if rank else ""
    print(
        f"{PROG}: internal error{where}: {type(exc).__name__}: {exc}. This is a bug in granpetsc or a "
        "plugin; rerun with GRANPETSC_DEBUG=1 for a traceback and report it.",
        file=sys.stderr,
        flush=True,
    )
    mpi = sys.modules.get("mpi4py.MPI")
    if mpi is not None:
        try:
            if mpi.Is_initialized() and not mpi.Is_finalized() and mpi.COMM_WORLD.size > 1:
                mpi.COMM_WORLD.Abort(1)
        except Exception:
            pass
    return 1


# ----------------------------------------------------------------------------- check


def cmd_check(args, petsc_args=()) -> int:
    """Validate the scene as ``run`` does before writing anything; print a short summary; 0 if
    valid (errors raise InputError)."""
    petsc4py, _ = _import_parallel_stack()
    petsc4py.init([sys.argv[0] if sys.argv and sys.argv[0] else PROG, *petsc_args])
    from granpetsc.config import load_scene
    from granpetsc.config.preflight import preflight

    scene = load_scene(args.scene, args.set)
    preflight(scene, petsc_args)
    _print(format_summary(scene))
    if args.dump:
        _print("---\n" + scene.to_yaml().rstrip())
    return 0


def _params(spec) -> str:
    if not spec.params:
        return spec.name
    inner = ", ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                      for k, v in spec.params.items())
    return f"{spec.name} ({inner})"


def format_summary(scene) -> str:
    """A few lines describing a validated scene (SI, lengths also in grain diameters d)."""
    from granpetsc.config import scene_layout

    layout = scene_layout(scene.model)
    if layout is not None:
        return layout.describe(scene)
    g, c, n = scene.grains, scene.cell, scene.numerics
    d = g.diameter
    lines = [
        f"scene OK: {scene.source_path or '<dict>'}",
        f"  model     {scene.model_name}",
        f"  grains    {g.count} grains, d = {d:.4g} m, m = {g.mass:.4g} kg "
        f"(density {g.density:.5g} kg/m^3), e = {g.restitution:g}",
        f"  cell      R = {c.radius:.4g} m ({c.radius / d:.3g}d), H = {c.height:.4g} m ({c.height / d:.3g}d), "
        f"mean packing {scene.mean_packing:.3g}",
        "  walls     " + "; ".join(f"{name}: {_params(spec)}" for name, spec in scene.walls.items()),
        f"  forcing   {_params(scene.forcing)}",
        f"  closure   {_params(scene.closure)}",
        f"  numerics  grid {' x '.join(map(str, n.grid))} ({'r x z' if len(n.grid) == 2 else 'z'}), "
        f"cycles {n.min_cycles}..{n.cycles}, "
        f"{n.output_phases} phases/cycle"
        + (f", end_time {n.end_time:g} s" if n.end_time is not None else "")
        + (f", petsc: {' '.join(f'-{k} {v}'.strip() for k, v in n.petsc.items())}" if n.petsc else ""),
        f"  output    {scene.output.path}" + (" (every phase)" if scene.output.every_phase else ""),
    ]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- plugins


def cmd_plugins(args) -> int:
    """Print the table of installed plugins (no plugin is imported)."""
    from granpetsc import plugins

    rows = plugins.describe()
    header = ("GROUP", "NAME", "MODULE:OBJECT", "DISTRIBUTION", "VERSION")
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    for row in [header, *rows]:
        _print("  ".join(str(v).ljust(w) for v, w in zip(row, widths)).rstrip())
    if not rows:
        _print("(no plugins installed)")
    return 0


# ----------------------------------------------------------------------------- run


def _import_parallel_stack():
    """Import petsc4py (not yet PETSc), mpi4py.MPI and h5py; report missing ones as one error."""
    from granpetsc.doctor import ensure_petsc_dir

    ensure_petsc_dir()
    missing = []
    mods = {}
    for name in ("numpy", "yaml", "petsc4py", "mpi4py", "h5py"):
        try:
            if name == "mpi4py":
                from mpi4py import MPI

                mods[name] = MPI
            else:
                mods[name] = __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise _MissingDependencies(missing)
    return mods["petsc4py"], mods["mpi4py"]


class _MissingDependencies(GranpetscError):
    exit_code = 1

    def __init__(self, names):
        self.names = names
        super().__init__(_dependency_advice(names))


#: ``extra=`` of log records meant for run.log only (the CLI reports the error on the console itself).
_FILE_ONLY = {"file_only": True}


def _not_file_only(record) -> bool:
    return not getattr(record, "file_only", False)


def _setup_logging(outdir: Path, rank: int, append: bool = False) -> list[logging.Handler]:
    """granpetsc logger: rank-0 console (INFO) and OUTDIR/run.log (continued if ``append``);
    other ranks warnings to stderr."""
    handlers: list[logging.Handler] = []
    if rank == 0:
        console = logging.StreamHandler(sys.stdout)
        console.setLevel(logging.INFO)
        console.setFormatter(_ConsoleFormatter())
        console.addFilter(_not_file_only)
        handlers.append(console)
        logfile = logging.FileHandler(outdir / "run.log", mode="a" if append else "w",
                                      encoding="utf-8")
        logfile.setLevel(logging.DEBUG)
        logfile.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(name)s: %(message)s"))
        handlers.append(logfile)
    else:
        err = logging.StreamHandler(sys.stderr)
        err.setLevel(logging.WARNING)
        err.setFormatter(logging.Formatter(f"[rank {rank}] %(levelname)s %(name)s: %(message)s"))
        err.addFilter(_not_file_only)
        handlers.append(err)
    for h in handlers:
        log.addHandler(h)
    log.setLevel(logging.DEBUG if rank == 0 else logging.WARNING)
    log.propagate = False
    return handlers


def _teardown_logging(handlers) -> None:
    for h in handlers:
        log.removeHandler(h)
        h.close()


class _ConsoleFormatter(logging.Formatter):
    """Plain message for INFO, ``LEVEL: message`` otherwise."""

    def format(self, record):
        msg = super().format(record)
        return msg if record.levelno == logging.INFO else f"{record.levelname}: {msg}"


def _write_text(path: Path, text: str) -> None:
    from granpetsc.io.atomic import atomic_write_text

    atomic_write_text(path, text)


def _agree(comm, fn):
    """``fn()`` on every rank; if it raises InputError on any rank, every rank raises the first."""
    result, problem = None, None
    try:
        result = fn()
    except InputError as exc:
        problem = exc
    if comm.size > 1:
        problems = comm.allgather(problem)
        problem = next((p for p in problems if p is not None), None)
    if problem is not None:
        raise problem
    return result


def _outdir_path(args) -> Path:
    if args.outdir is None:
        return Path("out") / Path(args.scene).stem
    if not args.outdir.strip():
        raise InputError("-o/--outdir needs a directory name, got an empty string. Leave -o out for "
                         f"the default out/{Path(args.scene).stem}, or name a directory.")
    return Path(args.outdir)


def _check_inputs_outside(scene_file, scene, outdir: Path) -> None:
    """Neither the scene file nor a file a section reads (e.g. a DEM restart) may be one of the
    files the run writes (or --overwrite deletes) in OUTDIR."""
    from granpetsc.io.outdir import RUN_FILES

    stem = os.path.splitext(scene.output.path)[0]
    written = (*RUN_FILES, f"{stem}.h5", f"{stem}.xdmf", "result.h5", "result.xdmf")
    for key, path in ((None, scene_file), *scene.input_paths()):
        if not path:
            continue
        path = Path(path)
        if path.resolve().parent == outdir.resolve() and path.name in written:
            what = f"file of {key}" if key else "scene file"
            raise InputError(
                f"the {what} {str(path)!r} is in the output directory, where this run writes its "
                f"own {path.name}: it would be overwritten. Run into another directory, e.g. "
                f"-o {outdir.resolve()}_run.", key=key)


def _check_resume(args, scene, model_cls, outdir: Path):
    """``--resume``: OUTDIR's checkpoint.h5 must be one this scene's model continues."""
    if args.overwrite:
        raise InputError("--resume continues the run in OUTDIR and --overwrite deletes it: give "
                         "one of them.")
    check = getattr(model_cls, "check_resume", None)
    if check is None:
        raise InputError(f"--resume: model {scene.model_name} cannot continue from a checkpoint "
                         "with --resume. Run it without --resume (with --overwrite to replace "
                         "OUTDIR's files).")
    check(scene, outdir / "checkpoint.h5")


def _ranks_on_node(comm) -> int:
    try:
        from mpi4py import MPI

        local = comm.Split_type(MPI.COMM_TYPE_SHARED)
        size = local.size
        local.Free()
        return size
    except Exception:  # an MPI without shared-memory split: assume one node
        return comm.size


def _out_of_memory(scene, model_cls, comm) -> SolverError:
    from granpetsc.config.preflight import grid_memory_estimate

    estimate = getattr(model_cls, "memory_estimate", None)
    need, what, *_ = (estimate(scene, ranks=comm.size) if estimate is not None
                      else grid_memory_estimate(scene, comm.size))
    return SolverError(f"out of memory: {what} need about {need / 1e9:.3g} GB per rank (an "
                       "estimate). Use a coarser numerics.grid, more ranks or a machine with more "
                       "memory.")


def _is_out_of_memory(exc) -> bool:
    if isinstance(exc, MemoryError):
        return True
    petsc = sys.modules.get("petsc4py.PETSc")
    return petsc is not None and isinstance(exc, petsc.Error) and getattr(exc, "ierr", None) == 55


def _warn_unused(scene, petsc_args, comm) -> None:
    """A warning naming the PETSc options of the scene and the command line nobody read, from
    rank 0 (a working rank: ranks that wait while fewer solve read no options, see
    :mod:`granpetsc.ranks`)."""
    from granpetsc.petsc_options import option_name, parse_args, unused_options

    if comm.rank != 0:
        return
    names = [option_name(k) for k in scene.numerics.petsc] + [n for n, _ in parse_args(petsc_args)]
    if not names:
        return
    unused = unused_options(names)
    if unused:
        log.warning("PETSc options given but not used by this run: %s (misspelt, or for a solver "
                    "model %s does not use)", " ".join(f"-{n}" for n in unused), scene.model_name)


def _interrupted(exc) -> int:
    """Report an interruption in one line; abort the other ranks if the model left them behind."""
    when = f" at t = {exc.time_s:.6g} s" if exc.time_s is not None else ""
    if exc.state_path:
        where = f"the state is in {exc.state_path}"
    else:
        where = "the model saved no state (it does not handle granpetsc.errors.Interrupted)"
    _print(f"{PROG}: interrupted by {exc.signal_name}{when}; {where}", err=True)
    mpi = sys.modules.get("mpi4py.MPI")
    if exc.state_path is None and mpi is not None:
        try:  # a model that did not stop collectively may have left ranks waiting in MPI
            if mpi.Is_initialized() and not mpi.Is_finalized() and mpi.COMM_WORLD.size > 1:
                mpi.COMM_WORLD.Abort(exc.exit_code)
        except Exception:
            pass
    return exc.exit_code


def cmd_run(args, petsc_args) -> int:
    """Check everything, lock OUTDIR, run the scene's model; write scene.yaml, summary.json, run.log.

    Invalid input found before the first step leaves nothing behind (exit 2); SIGINT/SIGTERM become
    :class:`~granpetsc.errors.Interrupted` (:mod:`granpetsc.io.interrupt`).
    """
    from granpetsc.io import interrupt

    outdir = _outdir_path(args)
    petsc4py, MPI = _import_parallel_stack()
    petsc4py.init([sys.argv[0] if sys.argv and sys.argv[0] else PROG, *petsc_args])
    comm = MPI.COMM_WORLD
    _State.rank = comm.rank

    from granpetsc.config import load_scene
    from granpetsc.config.preflight import preflight
    from granpetsc.io.outdir import OutputDir, write_summary
    from granpetsc.petsc_options import apply_scene_options
    from granpetsc.ranks import run_model

    scene = _agree(comm, lambda: load_scene(args.scene, args.set))
    model_cls = _agree(comm, lambda: preflight(scene, petsc_args, ranks=comm.size,
                                               ranks_on_node=_ranks_on_node(comm)))
    _agree(comm, lambda: _check_inputs_outside(args.scene, scene, outdir))
    if args.resume:
        _agree(comm, lambda: _check_resume(args, scene, model_cls, outdir))
    out = OutputDir(outdir, scene.output.path, comm).open(overwrite=args.overwrite,
                                                          resume=args.resume)
    if args.overwrite and comm.rank == 0:
        from granpetsc.plot import remove_default_plots

        remove_default_plots(outdir)
    interrupt.install()
    handlers = []
    try:
        handlers = _setup_logging(outdir, comm.rank, append=args.resume)
        applied = apply_scene_options(scene.numerics.petsc)
        log.info("granpetsc %s: %s on %d rank(s) -> %s", __version__, args.scene, comm.size, outdir)
        if petsc_args:
            log.info("PETSc command-line options: %s", " ".join(petsc_args))
        if applied:
            log.info("PETSc options from the scene: %s", " ".join(f"-{k}" for k in applied))
        if comm.rank == 0:
            _write_text(outdir / "scene.yaml", scene.to_yaml())
        start = time.perf_counter()
        try:
            summary = run_model(model_cls, scene, comm, outdir,
                                resume=outdir / "checkpoint.h5" if args.resume else None)
        except SolverError as exc:
            if _is_out_of_memory(exc.__cause__):  # PETSc error 55 inside the solver
                exc = _out_of_memory(scene, model_cls, comm)
            log.error("solver failed after %.1f s: %s", time.perf_counter() - start, exc,
                      extra=_FILE_ONLY)
            _warn_unused(scene, petsc_args, comm)
            raise exc
        except InputError:
            _teardown_logging(handlers)
            handlers = []
            out.discard()
            raise
        except Interrupted as exc:
            log.error("interrupted by %s after %.1f s; state: %s", exc.signal_name,
                      time.perf_counter() - start, exc.state_path or "none saved", extra=_FILE_ONLY)
            raise
        except Exception as exc:
            if _is_out_of_memory(exc):
                error = _out_of_memory(scene, model_cls, comm)
                log.error("%s", error, extra=_FILE_ONLY)
                raise error from exc
            raise
        wall = time.perf_counter() - start
        summary = write_summary(scene, summary, comm, wall, outdir)
        _warn_unused(scene, petsc_args, comm)
        log.info("done in %.1f s (status %s); wrote %s", wall, summary.get("status", "?"), outdir)
        if summary.get("status") == "truncated":
            if summary.get("truncated_by") == "wall_time_limit":
                why = (f"numerics.wall_time_limit_s = {scene.numerics.wall_time_limit_s:g} s "
                       f"ended it; continue it with granpetsc run {args.scene} -o {outdir} --resume")
            else:
                why = ("a PETSc option such as -ts_max_steps or -ts_max_time ended it; PETSc "
                       "times are in units of sqrt(d/g)")
            if "truncated_at_pseudo_step" in summary:
                where = (f"the steady solve stopped after pseudo-step "
                         f"{summary['truncated_at_pseudo_step']}, before its steady state")
            elif "truncated_at_collisions" in summary:
                where = (f"the run stopped after {summary['truncated_at_collisions']} "
                         f"collisions, before its goal of {summary['goal_collisions']}")
            else:
                where = (f"the run stopped at t = {summary.get('truncated_at_s', float('nan')):.6g} "
                         f"s, before its goal t = {summary.get('goal_s', float('nan')):.6g} s")
            log.warning("%s (%s): exit code %d", where, why, EXIT_TRUNCATED)
            return EXIT_TRUNCATED
        return 0
    finally:
        _teardown_logging(handlers)
        interrupt.uninstall()
        out.release()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
