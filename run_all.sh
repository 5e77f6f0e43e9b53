#!/usr/bin/env bash
# The study from a fresh clone: set up .venv from environment.lock, train what the stored results
# lack, then regenerate every figure and table and the claims report from the stored runs.
#
# The clone holds every run of the study (data/runs/, data/readings/): the grid skips each run
# whose complete result is stored with the expected configuration hash, so on a fresh clone this
# trains nothing and regenerates the figures, tables and REPORT.md from the stored runs. To retrain
# the study from scratch and check it against the stored one, use --fresh DIR.
#
#   bash run_all.sh [--profile paper|quick|smoke] [--jobs N] [--tests [--fast]] [--fresh DIR]
#
#   --profile  paper (default): the paper's grid; quick: every figure, reduced seeds and episodes
#              (minutes, into data/quick); smoke: the tiny end-to-end check CI runs
#   --jobs     parallel training runs (default: the number of cores; one torch thread each)
#   --tests    set up, then run the test suite (pytest paper_tests, spread over --jobs test
#              processes by pytest-xdist, -n; the 25 slowest tests listed at the end) and exit
#              with its status; CI runs this
#   --fast     with --tests: only the tests marked neither slow nor data (pytest -m "not slow and
#              not data"): the simulator, learner, statistics and scripts on tiny inputs, in
#              minutes; the data tests check the committed runs and reports, the slow ones train
#   --fresh    retrain the profile's grid from scratch into DIR (a new or empty folder; no stored
#              run reused, the paper profile's base network too) and, for the paper profile, every
#              reading the clone stores (DIR/readings/NAME), then compare every run with the stored
#              run of the same name, curve.csv and greedy.json byte for byte (python -m shipcolav
#              verify --against DIR); exits with verify's status. No figure is redrawn. About a
#              day on 2 cores for the paper profile, under a minute for smoke (whose stored runs,
#              data/smoke, are committed; quick's are made by --profile quick first);
#              python -m shipcolav verify --sample N retrains N stored runs in minutes.
set -euo pipefail

invoked_from=$(pwd)
cd "$(dirname "${BASH_SOURCE[0]}")"

usage="usage: bash run_all.sh [--profile paper|quick|smoke] [--jobs N] [--tests [--fast]] [--fresh DIR]"
profile=paper
jobs=$(getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1)
tests=0
fast=0
fresh=
while [ $# -gt 0 ]; do
  case "$1" in
    --profile) [ $# -ge 2 ] || { echo "run_all.sh: --profile needs a value; $usage" >&2; exit 2; }
               profile=$2; shift 2 ;;
    --profile=*) profile=${1#*=}; shift ;;
    --jobs) [ $# -ge 2 ] || { echo "run_all.sh: --jobs needs a value; $usage" >&2; exit 2; }
            jobs=$2; shift 2 ;;
    --jobs=*) jobs=${1#*=}; shift ;;
    --tests) tests=1; shift ;;
    --fast) fast=1; shift ;;
    --fresh) [ $# -ge 2 ] && [ -n "$2" ] || { echo "run_all.sh: --fresh needs a folder; $usage" >&2; exit 2; }
             fresh=$2; shift 2 ;;
    --fresh=*) fresh=${1#*=}
               [ -n "$fresh" ] || { echo "run_all.sh: --fresh needs a folder; $usage" >&2; exit 2; }
               shift ;;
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
[ "$fast" = 0 ] || [ "$tests" = 1 ] || { echo "run_all.sh: --fast goes with --tests; $usage" >&2; exit 2; }
if [ -n "$fresh" ]; then
  case "$fresh" in /*) ;; *) fresh=$invoked_from/$fresh ;; esac  # as typed, from where it was run
  [ "$tests" = 0 ] || { echo "run_all.sh: --fresh and --tests do not go together" >&2; exit 2; }
  if [ -e "$fresh" ] && { [ ! -d "$fresh" ] || [ -n "$(ls -A "$fresh")" ]; }; then
    echo "run_all.sh: --fresh $fresh is not a new or empty folder (it would reuse what it holds)" >&2
    exit 2
  fi
fi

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
  # spread over --jobs processes (pytest-xdist; --jobs 1: in this process), a file's tests in one
  # process so its module fixtures are made once. Every test writes only under its own temporary
  # folder (the one shared fixture, a trained smoke grid, under a file lock), so any split of the
  # files gives the same results.
  workers=$jobs; [ "$jobs" -gt 1 ] || workers=0
  selection=(-n "$workers" --dist loadfile)
  [ "$fast" = 0 ] || selection+=(-m "not slow and not data")
  "$PY" -m pytest paper_tests --durations=25 "${selection[@]}" || status=$?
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

if [ -n "$fresh" ]; then  # the study from scratch into $fresh, then compared with the stored one
  # quick and smoke compare with that profile's stored grid (the clone stores smoke's, data/smoke):
  # said before anything is retrained, not after
  if ! compgen -G "$SHIPCOLAV_DATA/runs/*/*/layers=*/seed=*/result.json" > /dev/null; then
    echo "run_all.sh: --fresh compares with the stored runs in $SHIPCOLAV_DATA, and it holds none;" \
         "make them first: bash run_all.sh --profile $profile" >&2
    exit 2
  fi
  echo "== retraining the study from scratch (profile $profile, $jobs jobs) into $fresh"
  status=0
  if [ "$profile" = paper ]; then
    # every stored results root, each with the command that made it (shipcolav.study.fresh: the
    # grid from its own retrained base network, every reading, the 30-seed lines, the bf16 base
    # runs, the Imazu study and its CPU check; bf16 steps are skipped on a CPU without bf16)
    "$PY" -m shipcolav.study.fresh --out "$fresh" --jobs "$jobs" || status=$?
  else  # quick and smoke transfer, as their stored grids do, from the paper's data/base/model.pt
    "$PY" -m shipcolav grid --profile "$profile" --jobs "$jobs" --out "$fresh" || status=$?
  fi
  echo "== comparing $fresh with the stored runs in $SHIPCOLAV_DATA"
  "$PY" -m shipcolav verify --against "$fresh" --data "$SHIPCOLAV_DATA" || status=$?
  exit "$status"
fi
echo "== the grid (profile $profile, $jobs jobs) in $SHIPCOLAV_DATA: training only the runs it lacks"
echo "   (a complete stored run is skipped; on a fresh clone of the paper profile, none is trained)"
"$PY" -m shipcolav grid --profile "$profile" --jobs "$jobs" --out "$SHIPCOLAV_DATA"

# --- Step 3: figures, tables and the claims report, from the stored results --------------------
echo "== figures, tables, claims from the stored runs -> $SHIPCOLAV_FIGURES"
for name in fig1 fig2 fig3 fig4 fig5 fig6 fig7 fig8 table1 base_learning claims gifs layout \
            readings_doc; do
  echo "-- replication/$name.py"
  "$PY" "replication/$name.py"
done
if [ "$profile" = paper ]; then  # the readings (data/readings/) are the paper profile's
  # similarity and summary read data/similarity/measures.json, made from the paper's networks
  # (python -m shipcolav.study.probing regenerate, then measure: 41 retrained runs, hours on 2 cores;
  # not rerun here: measures.json is committed).
  # Every script that writes from data/readings/ or into REPORT.md runs here, claims.py above
  # first (test_run_all checks that no replication script is left out).
  for name in bf16_base bf16_grid forest reading_figures similarity summary template_settled \
              power imazu imazu_study population_registration population_study; do
    echo "-- replication/$name.py"
    "$PY" "replication/$name.py"
  done
fi
echo "== done: $SHIPCOLAV_FIGURES and $SHIPCOLAV_DATA are up to date"
