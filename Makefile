# susp_ros: the two newcomer commands are `make demo` and `make test`.
SHELL := /bin/bash
VENV ?= .venv
PYTEST_ARGS ?=

.PHONY: setup lint test test-core demo bench colcon-check clean
setup:
	@bash scripts/setup.sh

# ruff (rules and per-file exceptions in pyproject.toml) over the tree, mypy over the typed packages
lint: setup
	@$(VENV)/bin/ruff check .
	@$(VENV)/bin/mypy

test: setup
	@bash scripts/run_tests.sh $(PYTEST_ARGS)

# the pure tier alone (no ROS process): seconds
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
