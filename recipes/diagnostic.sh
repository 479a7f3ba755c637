#!/usr/bin/env bash
# The diagnostic study of background motion and PAQC's options (results/diagnostic/README.md): each variant below
# is recipes/study.sh's run of one preset with its overrides, in $DIAG_OUT/<variant>/<preset>-s<seed>, on
# cartpole-swingup at FRAMES frames, evaluated on the train look and DMC-GB's video_hard clips (walked in order)
# with the invariance probe at every evaluation. JOBS runs at a time (THREADS torch threads each, default 1);
# re-running it continues unfinished runs (resume=true) and skips finished ones.
#
#   recipes/diagnostic.sh                                   # every variant, seed 0 (then SEEDS="1")
#   VARIANTS="drq static" SEEDS="0 1" recipes/diagnostic.sh  # some of them
#   VARIANTS=per_frame SEEDS=2 JOBS=1 THREADS=2 recipes/diagnostic.sh  # one run alone, both cores
#   recipes/diagnostic.sh --list                            # the variants and their overrides
#   recipes/diagnostic.sh --report [RUN_ROOT ...]           # keep logs, evaluate finished runs, tabulate
#
# --report (from any checkout; RUN_ROOT defaults to $DIAG_OUT, each holding <variant>/<preset>-s<seed>): keeps every
# run's logs in $REPORT/<variant>/ (recipes/keep_runs.py), evaluates each finished run's checkpoint on the train
# look and video_hard, $EPISODES episodes each (50: every clip of a 50-clip copy once, walked in order), into
# $REPORT/<variant>/<preset>-s<seed>/final/ (kept when its checkpoint is not newer), and writes $REPORT/probe.md
# (recipes/probe_curves.py over every kept run). A kept run that another start from zero of the same name made is
# refused; FORCE=1 replaces it and its final evaluation (keep_runs.py --force).
#
# DMCGB_ROOT: DMC-GB's data (video_hard/ is evaluated; the video variant trains on video_easy/'s clips, which the
# evaluation does not show). Keep the checkout at one commit while the runs last (a worktree pinned to it).
set -u
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-100000}
SEEDS=${SEEDS:-0}
JOBS=${JOBS:-2}
DMCGB_ROOT=${DMCGB_ROOT:-../shared/data/dmcgb}
DIAG_OUT=${DIAG_OUT:-runs/diag}  # runs/diag/<variant>/<preset>-s<seed>
COMMON="eval.looks=[video_hard] eval.dmcgb_root=$DMCGB_ROOT"

# variant | preset | overrides (the axes: augmentation x loss, background motion, PAQC's reduction and clean action)
TABLE="
drq|drq|
static|pqda|
per_frame|pqda|augment.motion=per_frame
pan|pqda|augment.motion=pan
video|pqda|augment.motion=video augment.background=$DMCGB_ROOT/video_easy
fbda_svea|pqda|agent.consistency=svea
fbda_svea_per_frame|pqda|agent.consistency=svea augment.motion=per_frame
per_frame_sum|pqda|augment.motion=per_frame agent.reduce_heads=sum
per_frame_policy|pqda|augment.motion=per_frame agent.clean_action=policy
per_frame_sum_policy|pqda|augment.motion=per_frame agent.reduce_heads=sum agent.clean_action=policy
svea_static|svea|
svea_per_frame|svea|augment.motion=per_frame
"
ALL=$(echo "$TABLE" | cut -d'|' -f1 | xargs)
VARIANTS=${VARIANTS:-$ALL}

if [ "${1:-}" = "--report" ]; then
  shift
  PY=${PY:-.venv/bin/python}
  REPORT=${REPORT:-results/diagnostic}
  EPISODES=${EPISODES:-50}
  export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=1
  shopt -s nullglob
  for root in "${@:-$DIAG_OUT}"; do
    for run in "$root"/*/*-s*/; do
      run=${run%/}; variant=$(basename "$(dirname "$run")"); kept="$REPORT/$variant/$(basename "$run")"
      "$PY" recipes/keep_runs.py "$run" --out "$REPORT/$variant" ${FORCE:+--force} || exit 1
      ckpt="$run/checkpoint.pt"
      if ! "$PY" -c "import sys; from torchrl_pqda.runner.run_logs import is_finished; sys.exit(not is_finished('$run'))"; then
        echo "$run: not finished, not evaluated"
      elif [ -f "$kept/final/episodes.csv" ] && ! [ "$ckpt" -nt "$kept/final/episodes.csv" ]; then
        echo "$run: evaluated ($kept/final), kept"
      else
        "$PY" recipes/eval_cvdmc.py --ckpt "$ckpt" --looks train,video_hard --episodes "$EPISODES" \
          --dmcgb-root "$DMCGB_ROOT" --out "$kept/final" || exit 1
      fi
    done
  done
  kept=("$REPORT"/*/*-s*/)
  [ ${#kept[@]} -gt 0 ] || { echo "no runs under ${*:-$DIAG_OUT}" >&2; exit 1; }
  frames=$(seq -s, 8000 8000 "$FRAMES"),$FRAMES
  exec "$PY" recipes/probe_curves.py "${kept[@]%/}" --frames "$frames" --out "$REPORT"
fi

if [ "${1:-}" = "--list" ]; then
  echo "$TABLE" | grep -v '^$' | while IFS='|' read -r name preset overrides; do
    printf '%-22s algo=%-5s %s\n' "$name" "$preset" "$overrides"
  done
  exit 0
fi

jobs=()
for seed in $SEEDS; do
  for name in $VARIANTS; do
    line=$(echo "$TABLE" | grep "^$name|") || { echo "unknown variant $name; known: $ALL" >&2; exit 2; }
    IFS='|' read -r _ preset overrides <<< "$line"
    jobs+=("$name|$preset|$seed|$overrides")
  done
done
printf '%s\n' "${jobs[@]}" | xargs -P "$JOBS" -I{} bash -c '
  IFS="|" read -r name preset seed overrides <<< "{}"
  OUT='"$DIAG_OUT"'/$name PRESETS=$preset SEEDS=$seed JOBS=1 FRAMES='"$FRAMES"' \
    EXTRA="$overrides '"$COMMON"'" recipes/study.sh'
