"""Third-party closure path end to end: install the example package, discover, run, pass the kit.

The example (``examples/granpetsc-example-closure``) is a separate distribution with its own
``pyproject.toml``; this test pip-installs it (editable, idempotent) into the interpreter's
environment, as a user would, and then checks everything through subprocesses (the running process
read its entry points before the install).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "granpetsc-example-closure"

pytestmark = pytest.mark.serial_only


def _run(cmd, cwd=None, timeout=300):
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    env.setdefault("OMP_NUM_THREADS", "1")
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def _explain(proc):
    return f"exit {proc.returncode}\n--- stdout\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}"


@pytest.fixture(scope="module")
def example_installed():
    proc = _run([sys.executable, "-m", "pip", "install", "--no-build-isolation", "--no-deps", "-q",
                 "--disable-pip-version-check", "-e", EXAMPLE])
    assert proc.returncode == 0, "pip install of the example closure failed: " + _explain(proc)
    return EXAMPLE


def test_plugins_lists_example(example_installed, granpetsc_exe):
    proc = _run([granpetsc_exe, "plugins"])
    assert proc.returncode == 0, _explain(proc)
    rows = [line.split() for line in proc.stdout.splitlines()]
    row = next((r for r in rows if len(r) >= 2 and r[:2] == ["granpetsc.closures", "example_dilute"]), None)
    assert row is not None, proc.stdout
    assert "granpetsc_example_closure.dilute:DiluteBoltzmann" in row
    assert "granpetsc-example-closure" in row


def test_run_smoke_scene_with_example_closure(example_installed, granpetsc_exe, tmp_path):
    out = tmp_path / "out"
    # The example is the dilute (Boltzmann) limit, without excluded volume: it is run on a dilute
    # bed (10 grains: solid height 0.34 d), where that limit applies. The 110-grain smoke bed
    # (solid height 3.8 d) is dense and collapses onto the base under a dilute closure.
    proc = _run([granpetsc_exe, "run", ROOT / "configs" / "smoke.yaml", "-o", out,
                 "--set", "closure.model=example_dilute", "--set", "numerics.cycles=1",
                 "--set", "numerics.min_cycles=1", "--set", "grains.count=10"], cwd=tmp_path)
    assert proc.returncode == 0, _explain(proc)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["closure"] == "example_dilute"
    assert abs(summary["grains"]["relative_drift"]) < 1e-8
    scene = (out / "scene.yaml").read_text()
    assert "example_dilute" in scene


def test_example_passes_its_own_tests(example_installed):
    # its own tests use the `closure_conformance` fixture of granpetsc's pytest11 plugin
    proc = _run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
                cwd=example_installed)
    assert proc.returncode == 0, _explain(proc)
    assert " passed" in proc.stdout and "failed" not in proc.stdout
