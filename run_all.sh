#!/usr/bin/env bash
# The whole study from a fresh clone: set up .venv from environment.lock, train the grid, then
# regenerate every figure and table and the claims report.
#
#   bash run_all.sh [--profile paper|quick|smoke] [--jobs N] [--tests]
#
#   --profile  paper (default): the full grid of the paper; quick: every figure, reduced seeds and
#              episodes (minutes); smoke: the tiny end-to-end check CI runs
#   --jobs     parallel training runs (default: the number of cores; one torch thread each)
#   --tests    set up, then run the test suite (pytest paper_tests) and exit with its status
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")"

usage="usage: bash run_all.sh [--profile paper|quick|smoke] [--jobs N] [--tests]"
profile=paper
jobs=$(getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1)
tests=0
while [ $# -gt 0 ]; do
  case "$1" in
    --profile) [ $# -ge 2 ] || { echo "run_all.sh: --profile needs a value; $usage" >&2; exit 2; }
               profile=$2; shift 2 ;;
    --profile=*) profile=${1#*=}; shift ;;
    --jobs) [ $# -ge 2 ] || { echo "run_all.sh: --jobs needs a value; $usage" >&2; exit 2; }
            jobs=$2; shift 2 ;;
    --jobs=*) jobs=${1#*=}; shift ;;
    --tests) tests=1; shift ;;
    -h|--help) echo "$usage"; exit 0 ;;
    *) echo "run_all.sh: unknown argument '$1'; $usage" >&2; exit 2 ;;
  esac
done
case "$profile" in
  paper|quick|smoke) ;;
  *) echo "run_all.sh: unknown profile '$profile' (paper, quick or smoke)" >&2; exit 2 ;;
esac
case "$jobs" in
  ''|*[!0-9]*|0) echo "run_all.sh: --jobs needs a positive integer, got '$jobs'" >&2; exit 2 ;;
esac

# --- Step 1: the environment ------------------------------------------------------------------
# .venv is (re)installed when missing or when environment.lock changed since it was installed
# (the stamp is written last, so an interrupted install is redone on the next run).
PYTHON=${PYTHON:-python3}
stamp=.venv/.environment.lock.sha256
lock_hash=$(sha256sum environment.lock | cut -d' ' -f1)
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$lock_hash" ]; then
  "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' \
    || { echo "run_all.sh: $PYTHON is older than 3.11; set PYTHON=/path/to/python3.11" >&2; exit 1; }
  echo "== setting up .venv from environment.lock"
  [ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
  .venv/bin/python -m pip install --quiet -r environment.lock
  # setuptools is pinned in environment.lock, so the editable install needs no download.
  .venv/bin/python -m pip install --quiet --no-deps --no-build-isolation -e .
  echo "$lock_hash" > "$stamp"
fi
export SDL_VIDEODRIVER=dummy  # pygame draws off screen; no display is needed
export OMP_NUM_THREADS=1      # one torch thread per run; parallelism comes from --jobs
PY=.venv/bin/python

if [ "$tests" = 1 ]; then
  status=0
  "$PY" -m pytest paper_tests || status=$?
  exit "$status"
fi

# --- Step 2: the study --------------------------------------------------------------------------
# The paper profile's results live in data/ and figures/; any other profile's in data/$profile and
# figures/$profile, so a quick run never overwrites the paper's (override both with
# SHIPCOLAV_DATA and SHIPCOLAV_FIGURES). Every transfer starts from the committed data/base/model.pt.
if [ "$profile" = paper ]; then
  export SHIPCOLAV_DATA=${SHIPCOLAV_DATA:-data} SHIPCOLAV_FIGURES=${SHIPCOLAV_FIGURES:-figures}
else
  export SHIPCOLAV_DATA=${SHIPCOLAV_DATA:-data/$profile}
  export SHIPCOLAV_FIGURES=${SHIPCOLAV_FIGURES:-figures/$profile}
fi
echo "== training the grid (profile $profile, $jobs jobs) into $SHIPCOLAV_DATA"
"$PY" -m shipcolav grid --profile "$profile" --jobs "$jobs" --out "$SHIPCOLAV_DATA"

# --- Step 3: figures, tables and the claims report, from the stored results --------------------
echo "== figures, tables, claims -> $SHIPCOLAV_FIGURES"
for name in fig1 fig2 fig3 fig4 fig5 fig6 fig7 fig8 table1 base_learning claims gifs; do
  echo "-- replication/$name.py"
  "$PY" "replication/$name.py"
done
if [ "$profile" = paper ]; then  # the readings (data/readings/) are the paper profile's
  # similarity and summary read data/similarity/measures.json, made from the paper's networks
  # (python -m shipcolav.probing regenerate, then measure: 41 retrained runs, hours on 2 cores;
  # not rerun here: measures.json is committed).
  for name in forest reading_figures similarity summary; do
    echo "-- replication/$name.py"
    "$PY" "replication/$name.py"
  done
fi
echo "== done: $SHIPCOLAV_FIGURES and $SHIPCOLAV_DATA are up to date"
