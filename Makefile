# susp_ros: the two newcomer commands are `make demo` and `make test`.
SHELL := /bin/bash
VENV ?= .venv
PYTEST_ARGS ?=

.PHONY: setup lint test test-core demo bench colcon-check clean
setup:
	@bash scripts/setup.sh

# ruff (rules and per-file exceptions in pyproject.toml) over the tree, mypy over the typed packages
# (both run, so one run shows every finding; either failing fails the target)
lint: setup
	@rc=0; $(VENV)/bin/ruff check . || rc=1; $(VENV)/bin/mypy || rc=1; exit $$rc

test: setup
	@bash scripts/run_tests.sh $(PYTEST_ARGS)

# the in-process tier alone (no ROS process, no subprocess command): about a minute here
test-core: setup
	@bash scripts/run_tests.sh -m core $(PYTEST_ARGS)

demo: setup
	@bash scripts/with_ros_env.sh $(VENV)/bin/susp demo

bench: setup
	@bash scripts/with_ros_env.sh $(VENV)/bin/python bench/run_all.py

colcon-check: setup
	@bash scripts/colcon_check.sh

clean:
	rm -rf build install log results
