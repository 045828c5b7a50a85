#!/usr/bin/env bash
# make test: the whole suite (make setup has run), or what the arguments select
# (e.g. -m core). Ends with the 30 slowest tests. pytest exit 5 (no tests
# collected) counts as a failure.
set -u
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
. .venv/bin/activate
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export MPLBACKEND=Agg
python -m pytest -q -p no:cacheprovider --durations=30 "$@" tests
rc=$?
[ $rc -eq 5 ] && { echo "make test: no tests were collected" >&2; exit 1; }
exit $rc
