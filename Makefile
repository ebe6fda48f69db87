# granpetsc: set-up, demo and tests on Debian 12 (run as root, or with sudo for the apt step).
#   make demo   install everything, then run the main job on the bundled 38.2 Hz scene on 2 ranks
#   make test   install everything, then run the test suite serially and under mpiexec -n 2
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
MPIEXEC ?= mpiexec
export PETSC_DIR ?= /usr/lib/petsc
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
export OMP_NUM_THREADS := 1
DEBIAN_PACKAGES := python3 python3-venv python3-pip python3-setuptools python3-wheel \
  python3-numpy python3-yaml python3-pytest python3-scipy python3-matplotlib python3-sympy \
  python3-petsc4py python3-petsc4py-real python3-mpi4py python3-h5py-mpi python3-numba \
  python3-xarray python3-netcdf4 \
  petsc-dev libpetsc-real-dev openmpi-bin libopenmpi-dev
SCENE ?= configs/nmr_38hz.yaml
OUT ?= out/nmr_38hz

.PHONY: install demo test test-serial test-mpi smoke clean
install: $(VENV)/.installed

.deps.stamp:
	@if ! dpkg -s $(DEBIAN_PACKAGES) >/dev/null 2>&1; then \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $(DEBIAN_PACKAGES); \
	fi
	@touch $@

$(VENV)/.installed: .deps.stamp pyproject.toml
	/usr/bin/python3 -m venv --system-site-packages $(VENV)
	$(PY) -m pip install --no-build-isolation --no-deps --disable-pip-version-check -q -e .
	$(VENV)/bin/granpetsc doctor
	@touch $@

demo: install
	$(MPIEXEC) -n 2 $(VENV)/bin/granpetsc run $(SCENE) -o $(OUT)

smoke: install
	$(VENV)/bin/granpetsc run configs/smoke.yaml -o out/smoke

test: test-serial test-mpi

test-serial: install
	$(PY) -m pytest -q --color=no

test-mpi: install
	$(MPIEXEC) -n 2 $(PY) -m pytest -q --color=no -p no:cacheprovider -m "not serial_only"

clean:
	rm -rf $(VENV) .deps.stamp out build *.egg-info
