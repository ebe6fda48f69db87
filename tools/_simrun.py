"""Shared helpers of the benchmark tools: launch ``granpetsc run`` under mpiexec and read its outputs.

Used by ``work_precision.py``, ``memory_check.py`` and ``stress.py``; ``pyplot``/``save_figure``
by every tool that draws a PNG.  Only the standard library
is imported at module level (numpy where a function needs it), so ``--help`` is instant.

A run is one subprocess (``mpiexec -n RANKS granpetsc run SCENE -o OUTDIR --set ... PETSC...``)
in its own session, so that a timeout or Ctrl-C ends the whole process group we started and
nothing else.  Its stdout and stderr go to ``OUTDIR/tool_stdout.txt`` and ``tool_stderr.txt``.
"""

from __future__ import annotations

import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

#: Repository root (the parent of tools/).
REPO = Path(__file__).resolve().parents[1]
#: The venv's console script (the system python cannot see petsc4py).
DEFAULT_GRANPETSC = REPO / ".venv" / "bin" / "granpetsc"
DEFAULT_SCENE = REPO / "configs" / "nmr_38hz.yaml"

#: Process groups of the runs in progress (for kill_active on Ctrl-C from another thread).
ACTIVE: set = set()

_GRID_RE = re.compile(r"(\d+)\s*[x,X×\s]\s*(\d+)")


def parse_grid(text) -> tuple[int, int]:
    """``"4x16"``, ``"4,16"``, ``"[4, 16]"`` or a 2-sequence -> ``(nr, nz)``."""
    if isinstance(text, (list, tuple)) and len(text) == 2:
        return int(text[0]), int(text[1])
    found = _GRID_RE.findall(str(text))
    if len(found) != 1:
        raise ValueError(f"expected one grid NRxNZ (e.g. 8x32 or [8,32]), got {text!r}")
    return int(found[0][0]), int(found[0][1])


def parse_grids(items) -> list[tuple[int, int]]:
    """Grids from CLI words: ``4x16 8x32`` or one string ``"[4,16],[8,32]"`` (or a mix)."""
    grids = []
    for item in items:
        found = _GRID_RE.findall(str(item))
        if not found:
            raise ValueError(f"no grid NRxNZ in {item!r}")
        grids.extend((int(a), int(b)) for a, b in found)
    return grids


def parse_floats(items) -> list[float]:
    """Floats from CLI words, each possibly comma separated: ``1e-2 3e-3`` or ``1e-2,3e-3``."""
    out = []
    for item in items:
        out.extend(float(w) for w in str(item).replace(",", " ").split())
    return out


def grid_set(grid) -> str:
    """The ``--set`` override for a grid."""
    nr, nz = grid
    return f"numerics.grid=[{nr},{nz}]"


def grid_tag(grid) -> str:
    return f"{grid[0]}x{grid[1]}"


def mpi_env(extra=None) -> dict:
    """Environment for mpiexec as root on a small shared machine (oversubscribe, 1 thread)."""
    env = dict(os.environ)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("PETSC_DIR", "/usr/lib/petsc")
    env.update(extra or {})
    return env


def find_mpiexec(explicit=None) -> str:
    """The mpiexec to use (``--mpiexec``, else ``$MPIEXEC``, else the one on PATH)."""
    exe = explicit or os.environ.get("MPIEXEC") or shutil.which("mpiexec") or shutil.which("mpirun")
    if not exe:
        raise SystemExit("error: no mpiexec found; install openmpi-bin or pass --mpiexec")
    return exe


def add_common_arguments(parser, out_default: str, ranks_default: int = 2) -> None:
    """Options every tool shares: --scene, --out, --ranks, --set, --petsc, executables, --timeout."""
    parser.add_argument("--scene", default=str(DEFAULT_SCENE),
                        help="scene YAML (default: %(default)s)")
    parser.add_argument("--out", default=out_default, help="output directory (default: %(default)s)")
    parser.add_argument("--ranks", type=int, default=ranks_default,
                        help="MPI ranks per simulation (default: %(default)s)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                        help="extra scene override passed to every run (repeatable)")
    parser.add_argument("--petsc", default="", metavar='"OPTS"',
                        help='extra PETSc options for every run, one quoted string, e.g. "-snes_lag_jacobian 2"')
    parser.add_argument("--granpetsc", default=str(DEFAULT_GRANPETSC),
                        help="granpetsc executable (default: %(default)s)")
    parser.add_argument("--mpiexec", default=None, help="mpiexec executable (default: from PATH)")


def split_petsc(text) -> list[str]:
    """``--petsc`` string -> argv words."""
    return shlex.split(text or "")


def run_command(granpetsc, scene, outdir, sets=(), petsc=(), ranks=1, mpiexec=None, wrapper=()) -> list[str]:
    """argv of one ``granpetsc run`` under ``mpiexec -n ranks`` (``wrapper`` goes before granpetsc).

    With ``--overwrite``: the tools re-run into their own directories (:func:`run_simulation`
    repeats a run whose record does not match), which hold the previous run's files; granpetsc
    refuses such an OUTDIR without it.
    """
    cmd = [find_mpiexec(mpiexec), "-n", str(int(ranks)), *wrapper, str(granpetsc), "run", str(scene),
           "-o", str(outdir), "--overwrite"]
    for s in sets:
        cmd += ["--set", s]
    cmd += list(petsc)
    return cmd


@dataclass
class RunResult:
    """What one subprocess run gave."""

    cmd: list
    outdir: str
    returncode: int | None = None
    timed_out: bool = False
    wall_process_s: float = float("nan")
    stdout: str = ""
    stderr: str = ""
    summary: dict | None = None
    summary_nonfinite: list = field(default_factory=list)
    summary_problem: str | None = None
    reused: bool = False

    def to_dict(self) -> dict:
        return {"cmd": shlex.join(self.cmd), "outdir": self.outdir, "returncode": self.returncode,
                "timed_out": self.timed_out, "wall_process_s": self.wall_process_s,
                "summary_problem": self.summary_problem, "summary_nonfinite": self.summary_nonfinite,
                "reused": self.reused}


def _kill_group(proc, grace=10.0) -> None:
    """SIGTERM then SIGKILL the process group of ``proc`` (a session we started ourselves)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
            return
        except subprocess.TimeoutExpired:
            continue


def terminate_on_sigterm() -> None:
    """Make SIGTERM raise KeyboardInterrupt, so that a terminated tool ends the runs it started."""
    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, handler)


def kill_active() -> None:
    """End the process groups of all runs still in progress (started by this process)."""
    for proc in list(ACTIVE):
        _kill_group(proc, grace=3.0)


def run_simulation(cmd, outdir, timeout=None, env=None, reuse=False, echo=True) -> RunResult:
    """Run ``cmd`` (which writes ``outdir``) with an optional timeout; read summary.json after.

    With ``reuse`` and an ``outdir/tool_run.json`` recording the same command with exit code 0 and
    a summary.json beside it, the run is not repeated.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    record = outdir / "tool_run.json"
    res = RunResult(cmd=list(cmd), outdir=str(outdir))
    if reuse and record.exists() and (outdir / "summary.json").exists():
        try:
            old = json.loads(record.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("cmd") == shlex.join(cmd) and old.get("returncode") == 0:
            res.returncode = 0
            res.wall_process_s = old.get("wall_process_s", float("nan"))
            res.reused = True
            res.stdout = _read(outdir / "tool_stdout.txt")
            res.stderr = _read(outdir / "tool_stderr.txt")
            _load_summary_into(res, outdir / "summary.json")
            if echo:
                print(f"  reusing {outdir}", flush=True)
            return res
    # Stale results of an earlier run must not be mistaken for this one's.
    for stale in ("summary.json", "tool_run.json"):
        try:
            (outdir / stale).unlink()
        except FileNotFoundError:
            pass
    if echo:
        print(f"  $ {shlex.join(cmd)}", flush=True)
    out_path, err_path = outdir / "tool_stdout.txt", outdir / "tool_stderr.txt"
    start = time.perf_counter()
    with open(out_path, "w") as out, open(err_path, "w") as err:
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                env=env or mpi_env(), start_new_session=True)
        ACTIVE.add(proc)
        try:
            res.returncode = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            res.timed_out = True
            _kill_group(proc)
            res.returncode = proc.returncode
        except BaseException:
            _kill_group(proc, grace=3.0)
            raise
        finally:
            ACTIVE.discard(proc)
    res.wall_process_s = time.perf_counter() - start
    res.stdout, res.stderr = _read(out_path), _read(err_path)
    if (outdir / "summary.json").exists():
        _load_summary_into(res, outdir / "summary.json")
    record.write_text(json.dumps(res.to_dict(), indent=2) + "\n")
    return res


def _read(path) -> str:
    try:
        return Path(path).read_text(errors="replace")
    except OSError:
        return ""


def _load_summary_into(res: RunResult, path) -> None:
    try:
        res.summary, res.summary_nonfinite = load_summary(path)
    except (OSError, ValueError) as exc:
        res.summary_problem = f"unreadable summary.json: {exc}"


def load_summary(path):
    """(summary dict, list of JSON paths holding NaN/Infinity literals) of a summary.json."""
    bad_tokens = []

    def constant(token):
        bad_tokens.append(token)
        return float(token.replace("Infinity", "inf"))

    summary = json.loads(Path(path).read_text(), parse_constant=constant)
    nonfinite = list(nonfinite_paths(summary)) if bad_tokens else []
    return summary, nonfinite


def nonfinite_paths(obj, prefix="") -> list[str]:
    """JSON paths of non-finite floats in a nested dict/list."""
    out = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += nonfinite_paths(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += nonfinite_paths(v, f"{prefix}[{i}]")
    elif isinstance(obj, float) and not math.isfinite(obj):
        out.append(prefix)
    return out


def null_in_numeric_lists(obj, prefix="") -> list[str]:
    """JSON paths of ``null`` inside lists that otherwise hold numbers.

    granpetsc writes NaN/inf as ``null`` (strict JSON), so a null in a profile means NaN there.
    """
    out = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += null_in_numeric_lists(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list):
        if any(isinstance(v, (int, float)) and not isinstance(v, bool) for v in obj):
            out += [f"{prefix}[{i}]" for i, v in enumerate(obj) if v is None]
        for i, v in enumerate(obj):
            if isinstance(v, (dict, list)):
                out += null_in_numeric_lists(v, f"{prefix}[{i}]")
    return out


def resolve_scene(granpetsc, scene, sets=()) -> dict:
    """The fully resolved scene (``granpetsc check --dump``) as a dict; SystemExit(2) if invalid."""
    import yaml

    cmd = [str(granpetsc), "check", str(scene), "--dump"]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=mpi_env())
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        raise SystemExit(proc.returncode or 2)
    text = proc.stdout.split("\n---\n", 1)
    if len(text) != 2:
        raise SystemExit(f"error: unexpected output of {shlex.join(cmd)}")
    return yaml.safe_load(text[1])


_PETSC_STACK_RE = re.compile(r"^\s*\[\d+\]\s*\w+\(\) at \S+:\d+\s*$")


def error_paragraph(stderr: str) -> str:
    """The ``granpetsc: error: ...`` (or internal error) paragraph of a run's stderr, one line.

    PETSc stack frames (``[0] KSPSolve() at ./src/...:1071``) inside the paragraph are dropped.
    """
    lines = stderr.splitlines()
    for i, line in enumerate(lines):
        if re.search(r"granpetsc: (error|internal error)", line):
            para = [line.strip()]
            for nxt in lines[i + 1:]:
                if not nxt.strip() or re.match(r"^\S+: ", nxt) or nxt.startswith("---"):
                    break
                if not _PETSC_STACK_RE.match(nxt):  # drop PETSc's "[0] Func() at file:line" frames
                    para.append(nxt.strip())
            return " ".join(para)
    return ""


def runtime_warnings(stderr: str) -> list[str]:
    """Distinct Python warnings on ``stderr`` as ``"file.py:LINE: Category: message"``."""
    found = []
    for m in re.finditer(r"^(\S+?\.py):(\d+): (\w*Warning): (.*)$", stderr, re.M):
        text = f"{Path(m.group(1)).name}:{m.group(2)}: {m.group(3)}: {m.group(4).strip()}"
        if text not in found:
            found.append(text)
    return found


def traceback_text(stderr: str) -> str:
    """The last Python traceback of ``stderr`` (or "")."""
    idx = stderr.rfind("Traceback (most recent call last)")
    return stderr[idx:].strip() if idx >= 0 else ""


def fmt(value, spec=".3g", missing="—") -> str:
    """Format a number for a table; None/NaN as ``missing``."""
    if value is None:
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            return missing
        return format(value, spec)
    return str(value)


def markdown_table(header, rows) -> str:
    """A GitHub Markdown table (cells str()-ed, '|' escaped)."""
    def cell(v):
        return str(v).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def write_json(path, obj) -> None:
    """JSON with NaN written as null."""
    def clean(o):
        if isinstance(o, float) and not math.isfinite(o):
            return None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        return o

    Path(path).write_text(json.dumps(clean(obj), indent=2) + "\n")


def run_main(main) -> None:
    """Exit with ``main()``'s code; Ctrl-C ends the runs started (their process groups) with 130."""
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print("interrupted; the runs started were ended", file=sys.stderr)
        sys.exit(130)


def run_model_in_process(model_cls, scene, prefix="granpetsc_run_", read=None):
    """Run ``model_cls(scene, MPI.COMM_SELF)`` in a temporary directory; (summary, wall seconds),
    and with ``read`` also ``read(directory)``, called before the directory is removed (to take
    what the run wrote, e.g. result.h5)."""
    import tempfile

    from mpi4py import MPI

    with tempfile.TemporaryDirectory(prefix=prefix) as out:
        start = time.perf_counter()
        summary = model_cls(scene, MPI.COMM_SELF).run(out)
        wall = time.perf_counter() - start
        return (summary, wall) if read is None else (summary, wall, read(out))


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (tools run headless)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path, dpi=120):
    """Lay out, write ``path`` (PNG at ``dpi``) and release the figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
