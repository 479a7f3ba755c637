#!/usr/bin/env bash
# The three-seed study: cartpole-swingup, seeds 0 1 2, presets pqda sac svea, the same frame budget for
# every run; JOBS runs at a time, THREADS torch threads each (default 1: two runs on the 2 cores here; one run alone
# goes faster with THREADS=2, and threads is resume-safe). Each run checkpoints every CKPT_EVERY frames.
# Re-running this script continues unfinished runs (resume=true) and skips finished ones, so a study longer than
# one sitting is the same command again.
#
#   recipes/study.sh                                  # FRAMES=100000 JOBS=2 PRESETS="pqda sac svea" SEEDS="0 1 2"
#   FRAMES=8000 PRESETS=sac SEEDS=0 recipes/study.sh  # a short one
#   FRAMES=40000 PRESETS="sac pqda" SEEDS="0 1" OUT=runs/parity-fp32 EXTRA=precision=fp32 recipes/study.sh
#                                                     # the fp32 side of the bf16 parity check (recipes/parity.py)
#
# EXTRA: hydra overrides added to every run's command line, space-separated (after the study's own, so they win).
# The runs use this checkout's code (PYTHONPATH is set to it), whichever interpreter PY is.
#
# Logs: runs/study/<preset>-s<seed>.log beside each run dir; a finished run leaves runs/study/<preset>-s<seed>.finished.
# Keep the checkout at the commit the study started from until it ends: a resumed run runs the code it finds.
# Then recipes/study_report.sh exports, evaluates and tabulates the runs.
set -u
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-100000}
PRESETS=${PRESETS:-"pqda sac svea"}
SEEDS=${SEEDS:-"0 1 2"}
JOBS=${JOBS:-2}
OUT=${OUT:-runs/study}
PY=${PY:-.venv/bin/python}
CKPT_EVERY=${CKPT_EVERY:-4000}
THREADS=${THREADS:-1}
EXTRA=${EXTRA:-}
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
export MALLOC_MMAP_THRESHOLD_=${MALLOC_MMAP_THRESHOLD_:-4000000000} MUJOCO_GL=${MUJOCO_GL:-egl}

run_one() {  # $1 = preset, $2 = seed
  local dir="$OUT/$1-s$2" resume=false rc extra
  read -ra extra <<< "$EXTRA"  # split on spaces, no glob expansion (eval.looks=[train] stays as written)
  local log="$dir.log"  # beside the run dir: the recipe refuses to start a new run in a dir that holds files
  [ -f "$dir.finished" ] && { echo "$dir: finished, skipped"; return 0; }
  if [ -f "$dir/checkpoint.pt" ]; then resume=true; else rm -rf "$dir"; fi  # killed before its first checkpoint
  mkdir -p "$OUT"
  echo "$(date -u +%FT%TZ) start $dir resume=$resume" >> "$log"
  "$PY" recipes/pqda_sac.py task=cartpole-swingup "algo=$1" "seed=$2" "collect.frames=$FRAMES" "threads=$THREADS" \
    "checkpoint.every_frames=$CKPT_EVERY" "run_dir=$dir" "resume=$resume" "${extra[@]}" >> "$log" 2>&1
  rc=$?
  if [ "$rc" = 0 ]; then
    echo "$(date -u +%FT%TZ) finished" >> "$log"
    touch "$dir.finished"
  elif [ "$rc" = 75 ]; then  # stopped by a signal after its checkpoint: the next call resumes it
    echo "$(date -u +%FT%TZ) stopped by a signal (exit 75); run this script again to continue" | tee -a "$log" >&2
    return 75
  else
    { echo "$(date -u +%FT%TZ) $dir failed (exit $rc); the end of $log:"; tail -n 5 "$log"; } >&2
    echo "$(date -u +%FT%TZ) failed (exit $rc)" >> "$log"
    return 1
  fi
}
export -f run_one
export OUT FRAMES PY CKPT_EVERY THREADS EXTRA

# seed-major order: every preset gets seed 0 before any gets seed 1, so a study cut short stays balanced
# xargs exits non-zero when a run did: the script's status says whether every run finished
for s in $SEEDS; do for p in $PRESETS; do echo "$p $s"; done; done | xargs -P "$JOBS" -L 1 bash -c 'run_one "$0" "$1"'
