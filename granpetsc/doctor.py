"""``granpetsc doctor``: are the Debian-provided dependencies importable from this interpreter?

numpy, PyYAML, mpi4py, petsc4py and h5py (MPI build) come from Debian packages, not pip; a virtualenv
must be created from ``/usr/bin/python3`` with ``--system-site-packages`` to see them.
"""

from __future__ import annotations

import importlib
import os
import shutil
import sys
from pathlib import Path

APT_COMMAND = (
    "apt-get install python3-petsc4py python3-petsc4py-real python3-mpi4py python3-h5py-mpi "
    "openmpi-bin python3-yaml python3-numpy"
)
VENV_ADVICE = (
    "The virtualenv must be made from Debian's Python with access to its packages: "
    "/usr/bin/python3 -m venv --system-site-packages .venv && "
    ".venv/bin/python -m pip install --no-build-isolation --no-deps -e . (in the project directory)"
)
DEBIAN_PETSC_DIR = "/usr/lib/petsc"

#: module -> Debian package that provides it.
PACKAGES = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "mpi4py": "python3-mpi4py",
    "petsc4py": "python3-petsc4py python3-petsc4py-real",
    "h5py": "python3-h5py-mpi",
}


def ensure_petsc_dir() -> str | None:
    """Set PETSC_DIR to Debian's /usr/lib/petsc when unset and that exists; make petsc4py findable.

    Debian installs petsc4py under ``$PETSC_DIR/lib/python3/dist-packages`` (added to sys.path by
    ``petsc4py.pth``).  Returns the PETSC_DIR in effect, or None.
    """
    if not os.environ.get("PETSC_DIR") and os.path.isdir(DEBIAN_PETSC_DIR):
        os.environ["PETSC_DIR"] = DEBIAN_PETSC_DIR
    petsc_dir = os.environ.get("PETSC_DIR")
    if petsc_dir:
        site = os.path.join(petsc_dir, "lib", "python3", "dist-packages")
        if os.path.isdir(site) and site not in sys.path:
            sys.path.append(site)
    return petsc_dir


def missing_advice(missing) -> str:
    """One paragraph telling how to install the ``missing`` modules."""
    names = ", ".join(missing)
    return (
        f"missing Python modules: {names}. granpetsc uses Debian's builds of numpy, PyYAML, mpi4py, "
        f"petsc4py and h5py (MPI); install them with `{APT_COMMAND}` (as root). {VENV_ADVICE}. "
        "Run `granpetsc doctor` to check again."
    )


def _venv_status() -> tuple[bool, str]:
    """(ok, description) of the interpreter: a venv must include system site-packages."""
    exe = sys.executable
    if sys.prefix == sys.base_prefix:
        return True, f"interpreter {exe} (no virtualenv)"
    cfg = Path(sys.prefix, "pyvenv.cfg")
    system_site = False
    home = "?"
    try:
        for line in cfg.read_text().splitlines():
            key, _, value = line.partition("=")
            if key.strip() == "include-system-site-packages":
                system_site = value.strip().lower() == "true"
            elif key.strip() == "home":
                home = value.strip()
    except OSError:
        pass
    if not system_site:
        return False, f"virtualenv {sys.prefix} was made without --system-site-packages"
    return True, f"virtualenv {sys.prefix} (base {home}, system site-packages visible)"


def _check_module(name: str) -> tuple[bool, str]:
    try:
        if name == "petsc4py":
            ensure_petsc_dir()
            import petsc4py

            petsc4py.init(sys.argv[:1])
            from petsc4py import PETSc

            version = ".".join(str(v) for v in PETSc.Sys.getVersion())
            return True, f"petsc4py {petsc4py.__version__} (PETSc {version}, PETSC_DIR={os.environ.get('PETSC_DIR', '')})"
        mod = importlib.import_module(name)
    except Exception as exc:  # ImportError, or a broken shared library
        return False, f"{name}: {type(exc).__name__}: {exc}"
    version = getattr(mod, "__version__", "?")
    detail = f"{name} {version}"
    if name == "h5py":
        try:
            parallel = bool(mod.get_config().mpi)
        except Exception:
            parallel = False
        if parallel:
            detail += " (MPI build)"
        elif _debian_h5py_mpi_available():
            # Debian's h5py loads its MPI build only under mpiexec (OMPI_COMM_WORLD_SIZE set).
            detail += " (serial build outside mpiexec; MPI build h5py._debian_h5py_mpi installed)"
        else:
            return False, f"{detail} is a serial build; parallel output needs python3-h5py-mpi"
    if name == "mpi4py":
        try:
            from mpi4py import MPI

            detail += f" ({MPI.Get_library_version().splitlines()[0].strip()})"
        except Exception as exc:
            return False, f"mpi4py.MPI: {type(exc).__name__}: {exc}"
    return True, detail


def _debian_h5py_mpi_available() -> bool:
    """Whether Debian's MPI build of h5py is installed (found, not imported)."""
    import importlib.util

    try:
        return importlib.util.find_spec("h5py._debian_h5py_mpi") is not None
    except (ImportError, ValueError):
        return False


def run_doctor(out=None) -> int:
    """Print one line per check to ``out`` (stdout); 0 if everything needed is there, else 1."""
    out = out or sys.stdout
    problems = []
    ok, text = _venv_status()
    print(f"{'ok' if ok else 'FAIL':8s}{text}", file=out)
    if not ok:
        problems.append("venv")
    missing = []
    for name in PACKAGES:
        ok, text = _check_module(name)
        print(f"{'ok' if ok else 'MISSING':8s}{text}", file=out)
        if not ok:
            missing.append(name)
            print(f"        -> {APT_COMMAND}", file=out)
    mpiexec = shutil.which("mpiexec")
    print(f"{'ok' if mpiexec else 'MISSING':8s}mpiexec: {mpiexec or 'not on PATH'}", file=out)
    if not mpiexec:
        missing.append("mpiexec")
        print("       -> apt-get install openmpi-bin", file=out)
    broken = _check_plugins(out) if not missing else []
    if missing or problems:
        print(file=out)
        print(missing_advice(missing) if missing else VENV_ADVICE, file=out)
        return 1
    if broken:
        print(f"\n{len(broken)} plugin(s) could not be imported (see above); scenes naming them fail.", file=out)
    else:
        print("\nall dependencies found.", file=out)
    return 0


def _check_plugins(out) -> list[str]:
    """Import every registered plugin; print broken ones as warnings."""
    from granpetsc import plugins
    from granpetsc.errors import InputError

    broken = []
    for group, name, target, dist, version in plugins.describe():
        try:
            plugins.load(group, name)
        except InputError as exc:
            broken.append(name)
            print(f"{'WARN':8s}{exc}", file=out)
    if not broken:
        print(f"{'ok':8s}plugins: {len(plugins.describe())} registered, all importable", file=out)
    return broken
