# Development entry points. Every target bootstraps $(VENV) first if it is missing or stale.
#   make demo   one loading cycle of the composed suite in the simulator (loading_cycle)
#   make report the kinematics report (Fig. 3b from the model) to build/report
#   make test   lint, then the whole pytest suite (what .ci/run does); one verdict everywhere:
#               property tests run a fixed, derandomized set of examples
#   make test-thorough  the same suite, property tests with 5000 random examples each (opt-in)
#   make lint   ruff check
#   make bench  run the benchmarks
#   make clean  remove build products (keeps the venv); make distclean also removes the venv

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
STAMP := $(VENV)/.stamp
REQUIREMENTS := requirements/venv.txt
# pip prints one harmless warning per package for this machine's absent extra index dirs.
PIP_FILTER := grep -v 'is ignored: it is neither a file nor a directory' || true

LINT_PATHS := $(wildcard umlm_ros test bench launch setup.py)
BENCH_CMD ?= $(PY) -m bench

.PHONY: venv demo report test test-thorough lint bench clean distclean

venv: $(STAMP)

# Re-runs when the requirements, setup.py or setup.cfg change.
# `-e . --no-deps --no-build-isolation`: deps come from $(REQUIREMENTS), and the venv's own
# setuptools builds the editable install (no isolated build env to download). PYTHONWARNINGS
# hides setuptools' harmless "Editable installation" banner. setup.cfg's [develop] script_dir
# does not apply to this PEP 660 install: console scripts land in $(VENV)/bin.
$(STAMP): $(REQUIREMENTS) setup.py setup.cfg
	python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip 2>&1 | { $(PIP_FILTER); }
	$(PIP) install -q -r $(REQUIREMENTS) 2>&1 | { $(PIP_FILTER); }
	PYTHONWARNINGS=ignore $(PIP) install -q --no-deps --no-build-isolation -e . 2>&1 | { $(PIP_FILTER); }
	$(PY) -c 'import umlm_ros, rclpy'
	touch $@

demo: $(STAMP)
	$(PY) -m umlm_ros.tools.loading_cycle --object sphere --gripper-group B

report: $(STAMP)
	$(PY) -m umlm_ros.tools.kinematics_report --output-dir build/report

lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINT_PATHS)

test: lint
	$(PY) -m pytest

# Random examples: a new counterexample is printed with its reproduction blob.
test-thorough: $(STAMP)
	$(PY) -m pytest --hypothesis-profile thorough

bench: $(STAMP)
	$(BENCH_CMD)

clean:
	rm -rf build install log .pytest_cache .ruff_cache .hypothesis *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
