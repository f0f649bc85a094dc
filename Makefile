# One-command set-up: `make run` and `make test` create .venv when missing, install the pinned
# dependencies and the package, then run the main job or the suite.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.neony-installed

# DDS stays on this machine unless the caller chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export MUJOCO_GL ?= egl

.PHONY: run test lint bench experiments facts setup clean

setup: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/neony_launch --trials 20

test: $(STAMP)
	$(PY) -m pytest

lint: $(STAMP)
	$(PY) -m ruff check neony_ros test setup.py

bench: $(STAMP)
	$(PY) -m neony_ros.bench.sim_throughput
	$(PY) -m neony_ros.bench.decision_overhead
	$(PY) -m neony_ros.bench.recorder_throughput
	$(PY) -m neony_ros.bench.bag_throughput

# The physical facts the README states, measured on the model (about a minute).
facts: $(STAMP)
	$(PY) -m neony_ros.experiments.physics_facts

# Long experiments (minutes): they print their figures and write the PNGs under docs/.
experiments: $(STAMP)
	$(PY) -m neony_ros.experiments.walking_curve --out docs/walking_curve.png
	$(PY) -m neony_ros.experiments.reaching_distances
	$(PY) -m neony_ros.experiments.walk_then_reach
	$(PY) -m neony_ros.experiments.reach_region

clean:
	rm -rf $(VENV) build install log .pytest_cache .ruff_cache
