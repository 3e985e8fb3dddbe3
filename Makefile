# trackctl: `make demo` reproduces the bundled studies into out/report, `make test` runs the
# test suite. Both create .venv (Python 3.11+) and install the package with its dev and ray
# extras first (Ray for the Ray executor test); `make test` also installs Debian's chromium for the report's browser test.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

DEMO_SCENARIOS := flexible-lag flexible-lag-serious flexible-lag-limited planar2-ctc \
	planar2-sensing industrial-tdc-gain industrial-tdc-circle industrial-tdc-line \
	industrial-tdc-load h4-pfc-circle h4-pfc-line veloce-l1 \
	spacecraft-ftc-healthy spacecraft-ftc-faults spacecraft-ftc-limited \
	impedance-wall-rigid impedance-wall-flexible \
	linear-motor-nominal linear-motor-payload linear-motor-disturbance linear-motor-p2p \
	linear-motor-detent-ilc planar2-gsa planar2-gsa-limited planar2-gsa-vertical \
	quadrotor-adrc quadrotor-adrc-doubled quadrotor-adrc-limited hydraulic-iarc hydraulic-iarc-p2p ur5-ctc-mujoco

.PHONY: demo test lint typecheck bench chromium clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e '.[dev,ray]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/trackctl reproduce $(DEMO_SCENARIOS) --seeds 5 --jobs $(JOBS) --out out/report

chromium:
	@command -v chromium >/dev/null 2>&1 || { \
		echo "installing Debian's chromium for the report's browser test"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

test: $(STAMP) chromium
	$(BIN)/python -m pytest -q -n 2

lint: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/ruff format --check src tests

typecheck: $(STAMP)
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/trackctl bench

clean:
	rm -rf $(VENV) out .pytest_cache
