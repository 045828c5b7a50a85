#!/usr/bin/env bash
# make test: the whole suite (make setup has run), or what the arguments select
# (e.g. -m core), on two pytest workers. Ends with the 30 slowest tests. pytest exit 5 (no tests
# collected) counts as a failure.
set -u
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
. .venv/bin/activate
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export MPLBACKEND=Agg
# two workers (pytest-xdist; SUSP_TEST_WORKERS=N to change, 0 for one process): each test file runs on one
# worker, and each worker has its own ROS domain ids (tests/conftest.py)
workers=${SUSP_TEST_WORKERS:-2}
par=()
[ "$workers" != 0 ] && par=(-n "$workers" --dist loadfile)
python -m pytest -q -p no:cacheprovider --durations=30 "${par[@]}" "$@" tests
rc=$?
[ $rc -eq 5 ] && { echo "make test: no tests were collected" >&2; exit 1; }
exit $rc
