#!/usr/bin/env bash
# make setup: create .venv, install the pinned dependencies, build the
# susp_interfaces package with CMake into the venv, install susp_ros so that
# ros2-run-style executables sit under .venv/lib/susp_ros/, and extend the
# venv's activate script. Idempotent: each step is skipped when the inputs it
# depends on are unchanged since its last successful run.
# On failure it prints one line saying what failed and leaves no success stamp.
set -u
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV=${SUSP_VENV:-$ROOT/.venv}
PY=${PYTHON:-python3}
OK="$VENV/.susp_setup_ok"
STAMPS="$VENV/.susp_stamps"
LOG="$VENV/setup.log"

fail() { echo "make setup: FAILED: $*" >&2; rm -f "$OK" "$STAMPS/verified"; exit 1; }
hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-32; }
fresh() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
did_work=0
mark() { mkdir -p "$STAMPS" && echo "$2" > "$STAMPS/$1" && rm -f "$STAMPS/verified"; did_work=1; }

t0=$(date +%s)
# one set-up at a time per venv (parallel make invocations, tests that re-run set-up)
exec 9>"$VENV.setup.lock"
flock 9
if [ -e "$VENV" ] && ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
  fail "$VENV is broken ($VENV/bin/python does not run): remove it with 'rm -rf $VENV' and run 'make setup' again"
fi
if [ ! -e "$VENV" ]; then
  "$PY" -m venv "$VENV" >/dev/null 2>&1 || { rm -rf "$VENV"; fail "could not create a virtual environment with '$PY -m venv $VENV' (need CPython 3.11 with venv)"; }
fi
if [ ! -f "$VENV/bin/activate" ]; then
  fail "$VENV is broken (no $VENV/bin/activate): remove it with 'rm -rf $VENV' and run 'make setup' again"
fi
rm -f "$OK"
: > "$LOG"
# shellcheck disable=SC1091
. "$VENV/bin/activate" && [ "$(dirname "$(command -v python)")" -ef "$VENV/bin" ] \
  || fail "$VENV is broken ('. $VENV/bin/activate' does not put $VENV/bin/python first on PATH): remove it with 'rm -rf $VENV' and run 'make setup' again"

# 1. pinned Python dependencies
h=$(hash_of requirements.txt constraints.txt)
if ! fresh deps "$h"; then
  echo "make setup: installing pinned dependencies into $VENV (log: $LOG)"
  python -m pip install --disable-pip-version-check --retries 1 --timeout 30 \
      -r requirements.txt -c constraints.txt >>"$LOG" 2>&1 \
    || fail "pip could not install requirements.txt (no network to the package registry, or a pin that does not resolve); details in $LOG"
  mark deps "$h"
fi

# 2. interface package susp_interfaces, built with CMake into the venv
h=$(hash_of msg_defs/CMakeLists.txt msg_defs/package.xml msg_defs/msg/* msg_defs/srv/* msg_defs/action/* requirements.txt)
if ! fresh interfaces "$h" || ! python -c 'import susp_interfaces.msg' >/dev/null 2>&1; then
  echo "make setup: building susp_interfaces (CMake) into $VENV"
  B="$ROOT/build/susp_interfaces_venv"
  rm -rf "$B" && mkdir -p "$B"
  { cmake -S msg_defs -B "$B" -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$VENV" \
        -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
    && cmake --build "$B" -j "$(nproc)" && cmake --install "$B"; } >>"$LOG" 2>&1 \
    || fail "building the interface package msg_defs/ (susp_interfaces) with CMake failed; details in $LOG"
  mark interfaces "$h"
fi

# 3. the susp_ros package itself (a real install: data files and launchers land in lib/ and share/)
h=$(hash_of setup.py setup.cfg package.xml resource/* config/* launch/* requirements.txt $(find susp_ros -name "*.py" -o -name py.typed | sort))
if ! fresh package "$h" || [ ! -x "$VENV/lib/susp_ros/plant" ] || [ ! -x "$VENV/bin/susp" ]; then
  echo "make setup: installing susp_ros into $VENV"
  python -m pip install --disable-pip-version-check --no-deps --no-build-isolation --force-reinstall . >>"$LOG" 2>&1 \
    || fail "pip install . of susp_ros failed; details in $LOG"
  # numba caches a kernel next to its source file: the tests run the source tree, make demo, the nodes and
  # the commands the installed copy, so both are compiled, side by side (numba compiles on one core)
  echo "make setup: compiling the numba kernels of the batch evaluator, the nodes and make demo (cached in the venv and the tree)"
  WARM_PY=$(cat <<'WARM'
from susp_ros.core.evaluate import EpisodeConfig, evaluate
from susp_ros.core.params import PAPER_DESIGNS
for par in (True, False):
    evaluate(list(PAPER_DESIGNS.values()), EpisodeConfig(duration=1.0), parallel=par)
from susp_ros.core.spectral_comfort import spectral_metrics
from susp_ros.core.model import build_model
from susp_ros.core.params import Vehicle
from susp_ros.core.road import ISO8608Road
spectral_metrics(build_model(Vehicle(), list(PAPER_DESIGNS.values())), ISO8608Road("C", 20.0), method="numba")
from susp_ros.core.nonlinear import CarOptions
for par in (True, False):  # the nonlinear car's compiled stepper (about a minute to compile from scratch)
    evaluate(list(PAPER_DESIGNS.values()), EpisodeConfig(duration=1.0, options=CarOptions(tyre_liftoff=True)),
             parallel=par)
import numpy as np  # the plant's car one step at a time and iso_metrics' contact of its states
from susp_ros.core.evaluate import EpisodeWatch
from susp_ros.core.plan import EpisodePlan
from susp_ros.episode import build_plant
plant = build_plant(Vehicle(), PAPER_DESIGNS["paper-ga-passive"], 1000.0, "passive", 0.01,
                    CarOptions(tyre_liftoff=True, bump_stop_k_front=1e4))
plant.step(np.zeros(4), np.zeros(4), np.zeros(4)); plant.element_force()
w = EpisodeWatch(EpisodePlan.for_plant(Vehicle(), PAPER_DESIGNS["paper-ga-passive"], "passive", 1000.0, 0.01),
                 track_contact=True)
w.stream(0, np.zeros((1, 16, 2)), np.zeros((2, 4)), np.zeros((1, 4, 2)), np.zeros((1, 4, 2))); w.end()
# the type signatures of the kernels that make demo's controller comparison and nonlinear-car
# sections reach: those sections at a tenth of their size
from susp_ros.core.params import PAPER_DESIGNS
from susp_ros.report import compare_controllers
from susp_ros.report_nonlinear import nonlinear_study
passive, active = (list(PAPER_DESIGNS[n].as_dict().values()) for n in ("paper-ga-passive", "paper-ga-active"))
compare_controllers(passive, active, seed=1, budget=80)
nonlinear_study(seed=1, budget=20)
WARM
)
  env -u PYTHONPATH python - <<<"$WARM_PY" >"$LOG.tree" 2>&1 &  # the source tree (the current directory)
  tree_pid=$!
  # the installed copy finds its share/ (config files) through AMENT_PREFIX_PATH, which step 4 adds to activate
  (cd "$VENV" && env -u PYTHONPATH AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" \
     python -P - <<<"$WARM_PY") >>"$LOG" 2>&1 \
    || fail "the numba kernels of the installed copy did not compile; details in $LOG"
  wait "$tree_pid" || fail "the numba kernels of the source tree did not compile; details in $LOG.tree"
  cat "$LOG.tree" >>"$LOG" && rm -f "$LOG.tree"
  mark package "$h"
fi

# 4. activate: AMENT_PREFIX_PATH, localhost discovery, the Fast DDS discovery profile
# (the block is rewritten when this script's version of it differs)
ACT_BLOCK=$(cat <<'ACT'
# --- susp_ros environment (added by make setup) ---
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"; export AMENT_PREFIX_PATH ;;
esac
case ":$PATH:" in
  *":$VIRTUAL_ENV/lib/susp_ros:"*) ;;
  *) PATH="$PATH:$VIRTUAL_ENV/lib/susp_ros"; export PATH ;;
esac
: "${ROS_AUTOMATIC_DISCOVERY_RANGE:=LOCALHOST}"; export ROS_AUTOMATIC_DISCOVERY_RANGE
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}${FASTDDS_DEFAULT_PROFILES_FILE:-}" ] \
   && [ -f "$VIRTUAL_ENV/share/susp_ros/config/fastdds_discovery.xml" ]; then
  case "${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}" in
    rmw_fastrtps*) FASTRTPS_DEFAULT_PROFILES_FILE="$VIRTUAL_ENV/share/susp_ros/config/fastdds_discovery.xml"
                   export FASTRTPS_DEFAULT_PROFILES_FILE ;;
  esac
fi
# --- end susp_ros environment ---
ACT
)
if [ "$(sed -n '/^# --- susp_ros environment/,/^# --- end susp_ros environment ---$/p' "$VENV/bin/activate")" != "$ACT_BLOCK" ]; then
  sed -i '/^# --- susp_ros environment/,/^# --- end susp_ros environment ---$/d' "$VENV/bin/activate"
  printf '%s\n' "$ACT_BLOCK" >> "$VENV/bin/activate"
fi

# 5a. headless Chromium for the report's browser test (tests/test_report_browser.py), where it is missing
# and apt-get is usable (root, or sudo without a password), as on CI's machine; tried once per venv
# (SUSP_NO_APT=1 skips it); without it that one test is skipped and says why
if ! command -v chromium >/dev/null 2>&1 && [ -z "${SUSP_NO_APT:-}" ] && [ ! -f "$STAMPS/chromium-tried" ] \
    && command -v apt-get >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then apt=(apt-get); elif sudo -n true 2>/dev/null; then apt=(sudo -n apt-get); else apt=(); fi
  if [ ${#apt[@]} -gt 0 ]; then
    echo "make setup: installing Debian's chromium for the report's browser test (log: $LOG)"
    { "${apt[@]}" update -qq && DEBIAN_FRONTEND=noninteractive "${apt[@]}" install -y -qq chromium; } >>"$LOG" 2>&1 \
      || echo "make setup: could not install chromium (details in $LOG); its test will be skipped" >&2
  fi
  mkdir -p "$STAMPS" && touch "$STAMPS/chromium-tried"
fi

# 5. the installed result must work before we claim success. After any step
# did work (or if no run has verified it yet) import everything; on a run that
# changed nothing, import the ROS parts (native libraries, generated interfaces,
# the package) and only locate the pure-Python dependencies (importing
# control/scipy/pymoo costs seconds, and a second run must stay fast).
if [ "$did_work" = 1 ] || [ ! -f "$STAMPS/verified" ]; then
  python - >>"$LOG" 2>&1 <<'CHECK' || fail "the installed environment does not import (rclpy, susp_interfaces, susp_ros); details in $LOG"
import rclpy, numpy, scipy, control, mcap, pymoo, susp_interfaces.msg, susp_interfaces.action, susp_ros
CHECK
  mkdir -p "$STAMPS" && echo ok > "$STAMPS/verified"
else
  python - >>"$LOG" 2>&1 <<'CHECK' || fail "the installed environment does not import (rclpy, susp_interfaces, susp_ros); details in $LOG"
import importlib.util
import rclpy, susp_interfaces.msg, susp_interfaces.action, susp_ros  # noqa: F401
missing = [m for m in ("numpy", "scipy", "control", "mcap", "pymoo") if importlib.util.find_spec(m) is None]
if missing:
    raise SystemExit(f"missing: {missing}")
CHECK
fi
touch "$OK"
echo "make setup: ready in $(( $(date +%s) - t0 )) s; activate with: . $VENV/bin/activate"
