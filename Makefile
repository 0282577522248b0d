# Quick start: `make demo` (set-up + main job) and `make test` (set-up + tests).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export AMENT_PREFIX_PATH := $(abspath $(VENV))
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: all test test-fast lint demo bench figures docs clean

all: test

$(STAMP): setup.py pyproject.toml lugre_tire_ros/model/_kernel.py requirements-ros.txt requirements-ros-test.txt package.xml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q -r requirements-ros.txt -r requirements-ros-test.txt -e '.[test,plot,fleet,fit]'
	touch $@

.venv: $(STAMP)

test: lint
	$(BIN)/python -m pytest -q test

# The suite without the benchmarks' smoke tests (marked slow); `make test`, what CI runs, has them.
test-fast: .venv
	$(BIN)/python -m pytest -q -m "not slow" test

# ruff (line length 99, pyproject.toml; the test extra installs it); `make test` runs it first.
LINTED := lugre_tire_ros test benchmarks scripts bags launch setup.py doc/conf.py
lint: .venv
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)

demo: .venv
	$(BIN)/lugre-tire demo --out demo_output

bench: .venv
	$(BIN)/python -m benchmarks --out bench_output --results doc/results

DOCS_STAMP := $(VENV)/.docs-installed

$(DOCS_STAMP): requirements-docs.txt $(STAMP)
	$(BIN)/pip install -q -r requirements-docs.txt
	touch $@

# Sphinx + MyST, as rosdoc2 builds doc/; -W: a warning fails the build.
docs: $(DOCS_STAMP)
	$(BIN)/lugre-tire figures --out doc/_generated > /dev/null
	$(BIN)/python -m sphinx -W --keep-going -q -b html doc doc/_build/html

figures: .venv
	$(BIN)/lugre-tire figures --out figures_output

clean:
	rm -rf $(VENV) demo_output bench_output figures_output build install log doc/_build doc/_generated
