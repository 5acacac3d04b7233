# Development entry points. Every target bootstraps $(VENV) first if it is missing or stale.
#   make demo   one loading cycle of the composed suite in the simulator (loading_cycle)
#   make report the kinematics report (Fig. 3b from the model) to build/report
#   make figures  regenerate every figure into docs/figures/: the model's (Fig. 3b, Figs. 11-12,
#               Fig. 13's PSO convergence and solution sets) and the recorded ones (plot_bag on
#               loading cycles of groups A and B, sphere and cylinder: Figs. 3b, 16-19)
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

LINT_PATHS := $(wildcard umlm_ros test bench design launch setup.py)
BENCH_CMD ?= $(PY) -m bench

.PHONY: venv demo report figures test test-thorough lint bench clean distclean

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

# Everything goes to a temporary directory first; docs/figures/ is replaced only once all of it
# was made. The cycles run one after another in a random DDS domain confined to this host (as
# the tests do), so that no other suite on the machine or the network can cross-talk. A cycle
# that ran to its end but did not lift the object is drawn all the same: group A drops the
# cylinder (docs/gripper_design.md), and its figures show it; any other failure stops make.
FIGURES_DIR := docs/figures
FIGURE_OBJECTS := sphere cylinder
FIGURE_CYCLE := --real-time-factor 1 --release --ros-args -p watchdog_timeout:=3.0

figures: $(STAMP)
	@start=$$(date +%s); tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; out=$$tmp/figures; \
	export ROS_DOMAIN_ID=$$((RANDOM % 101 + 1)) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; \
	export MPLBACKEND=Agg; mkdir -p $$out; \
	echo "figures: the model's (kinematics_report, gripper_force_figures, optimize_gripper)"; \
	$(PY) -m umlm_ros.tools.kinematics_report --output-dir $$tmp/report > $$tmp/report.log; \
	cp $$tmp/report/fig3b_angles.png $$out/; \
	$(PY) -m umlm_ros.tools.gripper_force_figures --output-dir $$out > /dev/null; \
	$(PY) -m umlm_ros.tools.optimize_gripper --objective paper --particles 100 --max-iter 60 \
	    --restarts 100 --group-name fig13_paper --output-dir $$tmp/pso --quiet > $$tmp/pso.log; \
	$(PY) -m umlm_ros.tools.optimize_gripper --objective robust --particles 100 --max-iter 100 \
	    --restarts 20 --group-name fig13_robust --output-dir $$tmp/pso --quiet >> $$tmp/pso.log; \
	cp $$tmp/pso/*.png $$out/; \
	echo "figures: the grasp envelope (bench/grasp_envelope.py, about 90 s)"; \
	$(PY) bench/grasp_envelope.py --figure $$out/grasp_envelope.png > $$tmp/envelope.log; \
	for object in $(FIGURE_OBJECTS); do \
	  for group in A B; do \
	    echo "figures: loading_cycle, the $$object with gripper group $$group"; \
	    code=0; $(PY) -m umlm_ros.tools.loading_cycle --object $$object --gripper-group $$group \
	        --bag-dir $$tmp/bags/$${object}_$$group $(FIGURE_CYCLE) > $$tmp/cycle.log 2>&1 \
	      || code=$$?; \
	    if [ $$code -eq 1 ] && grep -q 'loading_cycle failed: the object rose' $$tmp/cycle.log; \
	    then grep 'loading_cycle failed' $$tmp/cycle.log | sed 's/^/figures:   (drawn all the same) /'; \
	    elif [ $$code -ne 0 ]; then \
	      tail -n 40 $$tmp/cycle.log; echo "figures: the cycle failed"; exit 1; fi; \
	  done; \
	  $(PY) -m umlm_ros.tools.plot_bag $$tmp/bags/$${object}_A/* $$tmp/bags/$${object}_B/* \
	      --labels "group A, $$object" "group B, $$object" --output-dir $$out/$$object \
	      > /dev/null; \
	done; \
	rm -rf $(FIGURES_DIR); mkdir -p $(dir $(FIGURES_DIR)); cp -r $$out $(FIGURES_DIR); \
	echo "figures: $$(find $(FIGURES_DIR) -name '*.png' | wc -l) PNGs in $(FIGURES_DIR)/ after" \
	     "$$(( $$(date +%s) - start )) s"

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
