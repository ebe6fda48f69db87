"""Issue 9 reproducers through the real `granpetsc` command: `check` rejects what `run` rejects
(exit 2, the key or cause named, nothing written), OUTDIR locking and reuse, output.path, PETSc
option values, resources, interruptions, and the smaller items."""

import fcntl
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from conftest import ROOT, write_scene
from test_cli_errors import _env, granpetsc

pytestmark = pytest.mark.serial_only

SMOKE = ROOT / "configs" / "smoke.yaml"
DEM_SMOKE = ROOT / "configs" / "dem_smoke.yaml"


def _refused(proc, *needles, started=False):
    """exit 2, one error paragraph naming every needle, no traceback, nothing on stdout (unless
    the run had ``started``: then its start-up lines)."""
    text = proc.stdout + proc.stderr
    assert proc.returncode == 2, text
    assert proc.stderr.startswith("granpetsc: error: ") and proc.stderr.count("\n") == 1, text
    assert "Traceback" not in text and "internal error" not in text
    assert started or proc.stdout == ""
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)


def check_and_run_refuse(exe, tmp_path, scene, args, *needles):
    """`check` and `run` both refuse; `run` leaves no OUTDIR."""
    _refused(granpetsc(exe, "check", scene, *args, cwd=tmp_path), *needles)
    outdir = tmp_path / "out" / "run"
    _refused(granpetsc(exe, "run", scene, "-o", outdir, *args, cwd=tmp_path), *needles)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- item 8 / 9 / 10

REFUSED = [
    ("model-os-system", SMOKE, ["--set", "model=os:system"], ["model:", "import path"]),
    ("model-nosuchmod", SMOKE, ["--set", "model=nosuchmod:Model"], ["model:", "import path"]),
    ("closure-import-path", SMOKE, ["--set", "closure.model=os:system"], ["closure.model:"]),
    ("output-phases", SMOKE, ["--set", "numerics.output_phases=1e9"], ["numerics.output_phases:"]),
    ("scene-ts-type", SMOKE, ["--set", "numerics.petsc={ts_type: bogus}"],
     ["numerics.petsc.ts_type:", "'bogus'", "bdf"]),
    ("cli-ts-type", SMOKE, ["-ts_type", "bogus"], ["-ts_type", "'bogus'"]),
    ("cli-pc-type", SMOKE, ["-pc_type", "nonexistent"], ["-pc_type", "'nonexistent'", "lu"]),
    ("dt-max-zero", SMOKE, ["-ts_adapt_dt_max", "0"], ["-ts_adapt_dt_max", "> 0"]),
    ("snes-max-it", SMOKE, ["-snes_max_it", "-5"], ["-snes_max_it", ">= 0", "'-5'"]),
    ("diameter-1e300", SMOKE, ["--set", "grains.diameter=1e300"], ["grains.diameter:"]),
    ("grid-32bit", SMOKE, ["--set", "numerics.grid=[30000,30000]"],
     ["numerics.grid:", "32-bit", "unknowns"]),
    ("escape-relative", SMOKE, ["--set", "output.path=../../escaped.h5"], ["output.path:", "plain file name"]),
    ("escape-absolute", SMOKE, ["--set", "output.path=/tmp/escaped.h5"], ["output.path:"]),
    ("output-subdir", SMOKE, ["--set", "output.path=sub/dir/result.h5"], ["output.path:"]),
    ("output-checkpoint", DEM_SMOKE, ["--set", "output.path=checkpoint.h5"], ["output.path:", "checkpoint"]),
    ("rms-velocity-false", SMOKE, ["--set", "walls.base.model=richman",
                                   "--set", "walls.base.rms_velocity=false"], ["walls.base.rms_velocity:"]),
    ("dem-sample-interval", DEM_SMOKE, ["--set", "dem.sample_interval=0.1"], ["dem.sample_interval:", "dem.duration"]),
    ("dem-lattice", DEM_SMOKE, ["--set", "grains.count=300"], ["cell.height:", "initial lattice"]),
    ("dem-restart-missing", DEM_SMOKE, ["--set", "dem.restart=nope.h5"], ["dem.restart:", "does not exist"]),
    ("dem-dt", DEM_SMOKE, ["--set", "dem.dt=2e-5", "--set", "dem.sample_interval=2e-5"],
     ["dem.dt:", "Hertz contact", "Set dem.dt <= 1.4e-06 s"]),
    ("dem-dt-explodes", DEM_SMOKE, ["--set", "dem.dt=5e-5", "--set", "dem.sample_interval=5e-5"], ["dem.dt:"]),
]


@pytest.mark.parametrize("scene, args, needles", [r[1:] for r in REFUSED], ids=[r[0] for r in REFUSED])
def test_check_refuses_what_run_refuses(granpetsc_exe, tmp_path, scene, args, needles):
    check_and_run_refuse(granpetsc_exe, tmp_path, scene, args, *needles)


def test_deeply_nested_list(granpetsc_exe, tmp_path):
    scene = tmp_path / "deep.yaml"
    scene.write_text(SMOKE.read_text() + "output: {path: " + "[" * 5000 + "]" * 5000 + "}\n")
    check_and_run_refuse(granpetsc_exe, tmp_path, scene, [], "nests", "levels deep")


def test_bad_value_echo_is_bounded(granpetsc_exe, tmp_path):
    check_and_run_refuse(granpetsc_exe, tmp_path, SMOKE, ["--set", "cell.height=" + "9" * 5000 + "x"],
                         "cell.height:", "(5003 characters)")
    proc = granpetsc(granpetsc_exe, "check", SMOKE, "--set", "forcing.model=" + "s" * 5000, cwd=tmp_path)
    _refused(proc, "forcing.model:")
    assert len(proc.stderr) < 1000


def test_out_of_memory_estimate_under_ulimit(granpetsc_exe, tmp_path):
    """grid [4000, 4000] under `ulimit -v 4000000`: refused before allocating, with an estimate."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (4_000_000 * 1024, 4_000_000 * 1024))

    for cmd in (["check", SMOKE], ["run", SMOKE, "-o", tmp_path / "o"]):
        proc = subprocess.run([str(granpetsc_exe), *map(str, cmd), "--set", "numerics.grid=[4000,4000]"],
                              capture_output=True, text=True, timeout=300, env=_env(), cwd=tmp_path,
                              preexec_fn=limit)
        _refused(proc, "numerics.grid:", "out of memory", "GB per rank (an estimate)", "ulimit -v")
    assert not (tmp_path / "o").exists()


def test_speed_inf(granpetsc_exe, tmp_path):
    for speed in ("inf", "nan", "-1"):
        _refused(granpetsc(granpetsc_exe, "dem-restitution", DEM_SMOKE, "--contact", "grain-base",
                           "--speed", speed, cwd=tmp_path), "--speed")


def test_dem_restitution_dt_too_large(granpetsc_exe, tmp_path):
    """Was e = 60.28: now refused with the largest safe dt, which then works."""
    proc = granpetsc(granpetsc_exe, "dem-restitution", DEM_SMOKE, "--contact", "grain-base", "--speed",
                     "0.5", "--set", "dem.dt=1e-4", "--set", "dem.sample_interval=1e-4", cwd=tmp_path)
    _refused(proc, "dem.dt:", "Set dem.dt <= 2.1e-06 s")
    ok = granpetsc(granpetsc_exe, "dem-restitution", DEM_SMOKE, "--contact", "grain-base", "--speed",
                   "0.5", "--json", "--set", "dem.dt=2.1e-6", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert 0.6 < json.loads(ok.stdout)["e"] < 0.8


def test_empty_outdir_name(granpetsc_exe, tmp_path):
    _refused(granpetsc(granpetsc_exe, "run", SMOKE, "-o", "", cwd=tmp_path), "-o/--outdir", "empty")
    assert not (tmp_path / "out").exists()


def test_dem_without_lid_may_start_above_cell_height(granpetsc_exe, tmp_path):
    args = ["--set", "grains.count=300"]
    _refused(granpetsc(granpetsc_exe, "check", DEM_SMOKE, *args, cwd=tmp_path), "cell.height:")
    proc = granpetsc(granpetsc_exe, "check", DEM_SMOKE, *args, "--set", "dem.lid=false", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


# ----------------------------------------------------------------------------- item 5: OUTDIR


def _fake(tmp_path, scene_dict, model):
    d = dict(scene_dict, model=model)
    d["numerics"] = dict(d["numerics"], petsc={"ts_type": "rk", "snes_rtol": 1e-6})
    return write_scene(tmp_path, d, f"{model}.yaml")


def test_outdir_reuse_refused_then_overwrite_clears(granpetsc_exe, tmp_path, scene_dict):
    ok, failing = _fake(tmp_path, scene_dict, "test_ok"), _fake(tmp_path, scene_dict, "test_failing")
    out = tmp_path / "o"
    assert granpetsc(granpetsc_exe, "run", ok, "-o", out).returncode == 0
    (out / "notes.txt").write_text("mine")  # a file granpetsc did not write
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    proc = granpetsc(granpetsc_exe, "run", failing, "-o", out)
    _refused(proc, "another run's files", "result.h5", "summary.json", "--overwrite")
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    proc = granpetsc(granpetsc_exe, "run", failing, "-o", out, "--overwrite")
    assert proc.returncode == 3, proc.stderr
    left = {p.name for p in out.iterdir()}
    assert "result.h5" not in left and "summary.json" not in left  # the previous run's are gone
    assert {"run.log", "scene.yaml", "notes.txt"} <= left
    assert "test_failing" in (out / "scene.yaml").read_text()


def test_scene_file_inside_outdir_not_overwritten(granpetsc_exe, tmp_path):
    """`granpetsc run OUT/scene.yaml -o OUT [--overwrite]` would replace the user's scene file."""
    out = tmp_path / "o"
    out.mkdir()
    scene = out / "scene.yaml"
    shutil.copy(SMOKE, scene)
    for extra in ([], ["--overwrite"]):
        _refused(granpetsc(granpetsc_exe, "run", scene, "-o", out, *extra, cwd=tmp_path),
                 "the scene file", "would be overwritten")
    assert scene.read_text() == SMOKE.read_text() and [p.name for p in out.iterdir()] == ["scene.yaml"]


def test_outdir_locked_by_a_running_run(granpetsc_exe, tmp_path, scene_dict):
    out = tmp_path / "o"
    out.mkdir()
    with open(out / ".granpetsc.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fh.write(f"pid {os.getpid()} on testhost\n")
        fh.flush()
        proc = granpetsc(granpetsc_exe, "run", _fake(tmp_path, scene_dict, "test_ok"), "-o", out)
        _refused(proc, "in use by another granpetsc run", f"pid {os.getpid()} on testhost")
    assert [p.name for p in out.iterdir()] == [".granpetsc.lock"]


def test_input_error_after_start_up_leaves_nothing(granpetsc_exe, tmp_path, scene_dict):
    """An input error the model finds while running (after run.log, scene.yaml and a file of its
    own were written): exit 2 and OUTDIR, with the parents run created, removed."""
    out = tmp_path / "deep" / "o"
    proc = granpetsc(granpetsc_exe, "run", _fake(tmp_path, scene_dict, "test_rejecting"), "-o", out)
    _refused(proc, "numerics.grid:", "not valid for this grid", started=True)
    assert not (tmp_path / "deep").exists()
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")
    proc = granpetsc(granpetsc_exe, "run", _fake(tmp_path, scene_dict, "test_rejecting"), "-o", kept)
    _refused(proc, "numerics.grid:", started=True)
    assert [p.name for p in kept.iterdir()] == ["notes.txt"]


def test_unwritable_outdir(granpetsc_exe, tmp_path):
    base = Path(tempfile.mkdtemp(prefix="granpetsc-ro-"))
    try:
        base.chmod(0o755)
        scene = base / "smoke.yaml"
        shutil.copy(DEM_SMOKE, scene)
        scene.chmod(0o644)
        cache = base / "numba"  # numba's cache=True needs a writable cache for another user
        cache.mkdir(mode=0o777)
        cache.chmod(0o777)
        out = base / "ro"
        out.mkdir(mode=0o555)
        out.chmod(0o555)
        cmd = [str(granpetsc_exe), "run", str(scene), "-o", str(out)]
        if os.geteuid() == 0:  # root writes anywhere: run as nobody
            if shutil.which("setpriv") is None:
                pytest.skip("running as root without setpriv")
            cmd = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", *cmd]
        env = dict(_env(), NUMBA_CACHE_DIR=str(cache))
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, cwd=base)
        _refused(proc, "cannot write into the output directory", "Permission denied")
        assert list(out.iterdir()) == []
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_unused_petsc_options_warned(granpetsc_exe, tmp_path, scene_dict):
    out = tmp_path / "o"
    proc = granpetsc(granpetsc_exe, "run", _fake(tmp_path, scene_dict, "test_ok"), "-o", out,
                     "-ts_type", "bdf", "-tss_typo", "3")
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if "not used" in x)
    assert "-tss_typo" in line and "-ts_type" not in line  # the fake model reads ts_type
    assert "-tss_typo" in (out / "run.log").read_text()


# ----------------------------------------------------------------------------- item 7: signals


def _start(exe, *args, ranks=1, cwd=None):
    cmd = [str(exe), *map(str, args)]
    if ranks > 1:
        cmd = [shutil.which("mpiexec") or "mpiexec", "-n", str(ranks), *cmd]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
                            cwd=cwd, start_new_session=True)


def _wait_for(path, proc, timeout=120):
    end = time.time() + timeout
    while time.time() < end:
        if path.exists() and proc.poll() is None:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    raise AssertionError(f"{path} did not appear")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_dem_interrupt_writes_state(granpetsc_exe, tmp_path, sig, code):
    out = tmp_path / "o"
    proc = _start(granpetsc_exe, "run", DEM_SMOKE, "-o", out, "--set", "dem.duration=30", cwd=tmp_path)
    _wait_for(out / "checkpoint.h5", proc)  # the first tenth of the warm-up is done
    second = granpetsc(granpetsc_exe, "run", DEM_SMOKE, "-o", out, cwd=tmp_path)
    _refused(second, "in use by another granpetsc run")
    os.kill(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr
    name = signal.Signals(sig).name
    assert stderr.strip().splitlines() == [stderr.strip()]  # one line
    assert f"interrupted by {name} at t = " in stderr and f"the state is in {out / 'checkpoint.h5'}" in stderr
    assert "SystemError" not in stderr and "Traceback" not in stderr
    assert f"interrupted by {name}" in (out / "run.log").read_text()
    assert not (out / "summary.json").exists() and not (out / ".granpetsc.lock").exists()
    # the state is a valid restart of the same scene
    ok = granpetsc(granpetsc_exe, "check", DEM_SMOKE, "--set", "dem.duration=30", "--set",
                   f"dem.restart={out / 'checkpoint.h5'}", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr


def test_dem_interrupt_two_ranks(granpetsc_exe, tmp_path):
    """mpiexec turns SIGINT into SIGTERM of every rank (and exits 1 itself): both ranks stop at the
    same step, the state is written and said once."""
    out = tmp_path / "o"
    proc = _start(granpetsc_exe, "run", DEM_SMOKE, "-o", out, "--set", "dem.duration=30", ranks=2,
                  cwd=tmp_path)
    _wait_for(out / "checkpoint.h5", proc)
    os.kill(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert stderr.count("interrupted by SIGTERM at t = ") == 1, stderr
    assert f"the state is in {out / 'checkpoint.h5'}" in stderr and "Traceback" not in stderr
    assert "interrupted by SIGTERM" in (out / "run.log").read_text()


def test_continuum_interrupt_exit_code_and_log(granpetsc_exe, tmp_path):
    """kinetic_rz saves its state on SIGTERM: exit 143, one line naming checkpoint.h5 (the state
    after the last completed step), recorded in run.log; the checkpoint is a valid --resume."""
    out = tmp_path / "o"
    proc = _start(granpetsc_exe, "run", SMOKE, "-o", out, "--set", "numerics.cycles=500",
                  "--set", "numerics.min_cycles=500", cwd=tmp_path)   # ~30 s (50 cycles 3.4 s)
    _wait_for(out / "run.log", proc)
    time.sleep(3)
    os.kill(proc.pid, signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert stderr.startswith("granpetsc: interrupted by SIGTERM at t = ") and "Traceback" not in stderr
    assert stderr.strip().splitlines() == [stderr.strip()]
    assert f"the state is in {out / 'checkpoint.h5'}" in stderr
    log = (out / "run.log").read_text()
    assert "interrupted by SIGTERM" in log and "state written to" in log
    assert not (out / "summary.json").exists() and not (out / ".granpetsc.lock").exists()
    from granpetsc.config import load_scene
    from granpetsc.hydro import checkpoint

    attrs = checkpoint.check(out / "checkpoint.h5",
                             load_scene(SMOKE, ["numerics.cycles=500", "numerics.min_cycles=500"]))
    assert attrs["reason"] == "signal" and attrs["step"] > 0