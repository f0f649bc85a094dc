# One-command set-up: `make run` and `make test` create .venv when missing, install the pinned
# dependencies and the package, then run the main job or the suite.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
# Two installs: what running needs (`make run`), and the suite's tools and the extras on top.
STAMP := $(VENV)/.neony-installed
TEST_STAMP := $(VENV)/.neony-test-installed

# DDS stays on this machine unless the caller chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export MUJOCO_GL ?= egl

.PHONY: run paper sensitivity chain life test test-strict lint docs docs-figures bench bench-all soak experiments facts setup clean

setup: $(TEST_STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

# The suite's browser test renders the report's page in headless Chromium (Debian's package):
# installed here when missing and apt-get is usable (root); if it cannot be, one line says why
# and that test is skipped, never the set-up failed.
$(TEST_STAMP): $(STAMP) requirements-test.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-test.txt
	@why=''; \
	if [ -x /usr/bin/chromium ]; then :; \
	elif [ "$$(id -u)" != 0 ]; then why='not root, so apt-get cannot install it'; \
	elif ! command -v apt-get >/dev/null; then why='no apt-get on this machine'; \
	elif out=$$(DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium 2>&1); then \
	  echo 'make setup: installed chromium (apt-get) for the browser test of the report page'; \
	else why="apt-get install -y chromium failed: $$(echo "$$out" | tail -n 1)"; fi; \
	if [ -n "$$why" ]; then echo "make setup: no /usr/bin/chromium ($$why); the browser test of \
	the report page will be skipped."; fi
	@touch $(TEST_STAMP)

# `make run` = the paper's mechanism in at most 15 minutes on 2 cores: the three robot conditions
# (no_elation; elation: forced on, the paper's simulation; dynamic: elation once the far object
# is got after a prolonged frustrated spell, the paper's elation detected; 5 seeds, 50 epochs of
# 10 trials, walking onset after epoch 20), the infant protocol (4 groups x 10 seeds), then the
# report in runs/make-run/report. `make paper` is the full study at the paper's size (hours),
# `make chain` the grid of the detected chain, `make sensitivity` the robustness grids.
RUN_OUT ?= runs/make-run
PAPER_OUT ?= runs/paper
SENS_OUT ?= runs/sensitivity
ENGINE ?= local
# The experiment jobs run each run's nodes in one process (--compose: the same choices and bags
# as a process per node, in about half the time; docs/launch.md).
LAUNCH := $(VENV)/bin/neony_launch --compose
# Each step of `make paper` and `make sensitivity` is timed into $(TIMINGS); at their end one
# table says where the time went (steps, runs by kind, start-up, physics, reports).
TIMED = $(PY) -m neony_ros.analysis.timings stage --log $(TIMINGS) --name
TIMES = $(PY) -m neony_ros.analysis.timings report --log $(TIMINGS)
GROUPS := --group nine_month --group non_walker --group walker_with_help --group walker_without_help
run: $(STAMP)
	@start=$$(date +%s); rm -rf $(RUN_OUT) && \
	$(LAUNCH) --protocol robot --condition no_elation --condition dynamic --condition elation \
	  --seeds 5 --epochs 50 --onset-epoch 20 --trials-per-epoch 10 --jobs 3 --no-report \
	  --out $(RUN_OUT) && \
	$(LAUNCH) --protocol infant $(GROUPS) --seeds 10 --jobs 3 --no-report --out $(RUN_OUT) && \
	$(VENV)/bin/neony_report $(RUN_OUT)/robot-* $(RUN_OUT)/infant-* --out $(RUN_OUT)/report && \
	echo "make run: $$(( $$(date +%s) - start )) s; figures in $(RUN_OUT)/report; open $(RUN_OUT)/report/index.html"

paper: TIMINGS = $(PAPER_OUT)/timings.jsonl
paper: $(TEST_STAMP)
	rm -rf $(PAPER_OUT)
	$(TIMED) 'robot conditions' -- $(LAUNCH) --protocol robot --condition no_elation \
	  --condition dynamic --condition elation --seeds 10 --epochs 100 --jobs 2 --no-report \
	  --out $(PAPER_OUT)
	$(TIMED) 'elation from epoch 40' -- $(LAUNCH) --protocol robot --condition elation \
	  --elation-from-epoch 40 --seeds 10 --epochs 100 --jobs 2 --no-report \
	  --out $(PAPER_OUT)/elation_from_40
	$(TIMED) 'infant groups' -- $(LAUNCH) --protocol infant $(GROUPS) --seeds 10 --jobs 2 \
	  --no-report --out $(PAPER_OUT)
	$(TIMED) 'report' -- $(VENV)/bin/neony_report $(PAPER_OUT)/robot-* \
	  $(PAPER_OUT)/elation_from_40/robot-* $(PAPER_OUT)/infant-* --out $(PAPER_OUT)/report
	$(MAKE) sensitivity SENS_OUT=$(PAPER_OUT)/sensitivity TIMINGS=$(TIMINGS)
	$(TIMES) --title 'make paper' $(PAPER_OUT)

# The full chain (detected elation, condition dynamic) against no_elation at the paper's size,
# over the grid and targets fixed in neony_ros/experiments/chain_study.py (grid v3: 11 points, 10 seeds a
# point; 10-20 minutes a point on 2 cores, points already run are skipped); prints every point
# and seed. docs/mechanism.md reports it.
CHAIN_OUT ?= runs/chain
chain: $(TEST_STAMP)
	$(PY) -m neony_ros.experiments.chain_study --out $(CHAIN_OUT)

# Fig. 2 from stages of one dynamic robot's life (experimenter infant_history life) at the
# defaults (the chain grid's centre), 10 seeds a group; docs/mechanism.md 2b.
LIFE_OUT ?= runs/life
life: $(TEST_STAMP)
	rm -rf $(LIFE_OUT)
	$(LAUNCH) --protocol infant $(GROUPS) --seeds 10 --jobs 2 --no-report --out $(LIFE_OUT) \
	  --set experimenter.infant_history=life
	$(VENV)/bin/neony_report $(LIFE_OUT)/infant-* --out $(LIFE_OUT)/report

# The robustness of the claims around the defaults (hours on 2 cores): the after-onset shares of
# the forced contrast (elation, no_elation) over learning_rate x tau_gain at the paper's size,
# and Fig. 2's rates over learning_rate x infant_interest, 5 seeds a point (the defaults, 0.5,
# 4 and 20, are grid points); `make sensitivity ENGINE=ray` runs them as Ray tasks. Heat maps
# in $(SENS_OUT)/report-robot and report-infant (sensitivity_*.png).
sensitivity: TIMINGS = $(SENS_OUT)/timings.jsonl
sensitivity: $(TEST_STAMP)
	rm -rf $(SENS_OUT)
	$(TIMED) 'sensitivity: robot grid' -- $(LAUNCH) --protocol robot --condition elation \
	  --condition no_elation --seeds 5 --epochs 100 --sweep decision.learning_rate=0.3,0.5,0.7 \
	  --sweep decision.tau_gain=4,8 --engine $(ENGINE) --jobs 2 --no-report --out $(SENS_OUT)
	$(TIMED) 'sensitivity: infant grid' -- $(LAUNCH) --protocol infant $(GROUPS) --seeds 5 \
	  --sweep decision.learning_rate=0.3,0.5,0.7 --sweep experimenter.infant_interest=10,20,30 \
	  --engine $(ENGINE) --jobs 2 --no-report --out $(SENS_OUT)
	$(TIMED) 'sensitivity: robot report' -- $(VENV)/bin/neony_report $(SENS_OUT)/robot-* \
	  --out $(SENS_OUT)/report-robot
	$(TIMED) 'sensitivity: infant report' -- $(VENV)/bin/neony_report $(SENS_OUT)/infant-* \
	  --out $(SENS_OUT)/report-infant
	$(TIMES) --title 'make sensitivity' --steps 'sensitivity:' $(SENS_OUT)

test: $(TEST_STAMP)
	$(PY) -m pytest

# The suite with no second chance: a test that fails once fails the run (`make test` reruns a
# failed test once). STRICT_RUNS=3 runs it that many times in a row and stops at the first failure.
STRICT_RUNS ?= 1
test-strict: $(TEST_STAMP)
	@for i in $$(seq 1 $(STRICT_RUNS)); do \
	  echo "make test-strict: run $$i of $(STRICT_RUNS)"; \
	  $(PY) -m pytest --reruns 0 || exit 1; \
	done

lint: $(TEST_STAMP)
	$(PY) -m ruff check neony_ros test setup.py examples

# Regenerate the parameter tables of docs/nodes.md from the typed specs.
docs: $(TEST_STAMP)
	$(PY) -m neony_ros.config.docs

# Every benchmark prints its own figures; the targets come together in one table at the end.
BENCH_FIGURES ?= runs/bench-figures.jsonl
bench: $(TEST_STAMP)
	@mkdir -p $(dir $(BENCH_FIGURES)) && rm -f $(BENCH_FIGURES)
	NEONY_BENCH_FIGURES=$(BENCH_FIGURES) $(MAKE) --no-print-directory bench-all
	$(PY) -m neony_ros.bench.figures $(BENCH_FIGURES)

bench-all:
	$(PY) -m neony_ros.bench.end_to_end --profile
	$(PY) -m neony_ros.bench.startup --runs 10
	$(PY) -m neony_ros.bench.jobs_scaling
	$(PY) -m neony_ros.bench.jobs_scaling --epochs 30 --onset 15 --forms composed \
	  --label "30 epochs (make run's size)"
	$(PY) -m neony_ros.bench.paper_estimate
	$(PY) -m neony_ros.bench.sim_throughput --rounds 7
	$(PY) -m neony_ros.bench.sim_throughput --odom-every-sample --rounds 3
	$(PY) -m neony_ros.bench.decision_overhead
	$(PY) -m neony_ros.bench.recorder_throughput
	$(PY) -m neony_ros.bench.bag_throughput
	$(PY) -m neony_ros.experiments.sweep_cost --out runs/bench-sweep-cost --report-n 1,16,64,1000

# 10,000 trials through the multi-process graph with recording: memory growth of every node
# process and lost messages (published counts against the bag); 15-40 minutes. SOAK_ARGS adds
# options, e.g. `make soak SOAK_ARGS="--trials 500"`.
soak: $(TEST_STAMP)
	$(PY) -m neony_ros.bench.soak $(SOAK_ARGS)

# The physical facts the README states, measured on the model (about a minute).
docs-figures: $(STAMP)
	$(PY) -m neony_ros.experiments.walking_curve --out docs/walking_curve.png
	$(LAUNCH:--compose=) --trials 10 --out runs/docs-figures --force
	$(PY) -m neony_ros.experiments.live_view --bag runs/docs-figures/trials-seed0/bag \
	  --out docs/live_view.png

facts: $(TEST_STAMP)
	$(PY) -m neony_ros.experiments.physics_facts

# Long experiments (minutes): they print their figures and write the PNGs under docs/.
# The studies behind docs/results.md, into runs/ (about 20 minutes: the walking curve alone
# takes about 18). `make docs-figures` redraws the figures the docs show, into docs/.
experiments: $(TEST_STAMP)
	$(PY) -m neony_ros.experiments.walking_curve --out runs/experiments/walking_curve.png
	$(PY) -m neony_ros.experiments.reaching_distances
	$(PY) -m neony_ros.experiments.walk_then_reach
	$(PY) -m neony_ros.experiments.reach_region

clean:
	rm -rf $(VENV) build install log .pytest_cache .ruff_cache
