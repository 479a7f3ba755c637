#!/usr/bin/env bash
# The three-seed study's report, one command, once recipes/study.sh's runs exist. Re-running it
# continues: policies already exported and evaluated are kept.
#   0. keeps each finished run's config, csv scalars and log (without its progress bars) under $OUT/logs
#      (recipes/keep_runs.py): small files, so the report can be rebuilt once the run dirs are gone; a kept run that
#      another start from zero of the same name made is refused, and FORCE=1 replaces it (keep_runs.py --force);
#   1. exports every finished run's policy (recipes/export_policy.py --finished-only: encoder and actor, bf16,
#      <= 8 MB) to $POLICIES/<task>/<preset>-s<seed>.pt, with $POLICIES/<task>/manifest.json;
#   2. evaluates each policy (recipes/eval_cvdmc.py) on train, color_easy, color_hard, video_easy, video_hard and the
#      four CVDMC modes, $EPISODES episodes each, on DMC-GB's data found as the tests find it ($PQDA_DMCGB_ROOT, else
#      data/dmcgb, else ../shared/data/dmcgb beside the repository; none found: it stops), $JOBS policies at a
#      time, one thread each, into $OUT/eval/<task>/<preset>-s<seed>/ (a policy not newer than its episodes.csv
#      is skipped: a fresh clone gives both the same time);
#   3. aggregates the kept runs' learning curves and those episodes (recipes/aggregate.py) into $OUT: summary.md
#      (mean ± std over seeds and IQM [95 % stratified-bootstrap CI]), final.csv, curves.csv, curves.png (band
#      over seeds), runs.csv; $OUT/walltime.md (each run's wall time, from the kept logs: keep_runs.py --walltime); and
#      $OUT/commands.md, every command it ran.
#
#   RUNS=../study/runs/study recipes/study_report.sh      # the study's runs (from a checkout beside /work/study)
#   RUNS=runs/smoke EPISODES=1 MAX_STEPS=5 OUT=/tmp/report POLICIES=/tmp/report/policies recipes/study_report.sh
#
# Cost (results/bench/eval_cost.md): 9 runs x 9 modes x 30 episodes = 2430 episodes.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-runs/study}
POLICIES=${POLICIES:-results/policies}
OUT=${OUT:-results/study}
EPISODES=${EPISODES:-30}
LOOKS=${LOOKS:-train,dmcgb,cvdmc}
JOBS=${JOBS:-2}
MAX_STEPS=${MAX_STEPS:-}
PY=${PY:-.venv/bin/python}
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"  # this checkout's code, not whatever the venv installed
export MUJOCO_GL=${MUJOCO_GL:-egl} MALLOC_MMAP_THRESHOLD_=${MALLOC_MMAP_THRESHOLD_:-4000000000} OMP_NUM_THREADS=1
mkdir -p "$OUT/eval"
COMMANDS="$OUT/commands.md"
[ -f "$COMMANDS" ] || printf '# The study report, its commands (recipes/study_report.sh)\n\n' > "$COMMANDS"
echo "## $(date -u +%FT%TZ), commit $(git rev-parse HEAD 2>/dev/null || echo unknown)" >> "$COMMANDS"
log() { { printf '   '; printf ' %q' "$@"; echo; } >> "$COMMANDS"; echo "+ $*"; "$@"; }  # commands.md: as typed

ROOT=$("$PY" -c "from torchrl_pqda.data.dmcgb import find_root; r = find_root(); print(r or '')")
[ -n "$ROOT" ] || { echo "no DMC-GB data (\$PQDA_DMCGB_ROOT, data/dmcgb, ../shared/data/dmcgb): make data" >&2; exit 1; }
shopt -s nullglob
KEPT="$OUT/logs"  # not runs/: .gitignore ignores every runs/ folder
runs=("$RUNS"/*/checkpoint.pt)
[ ${#runs[@]} -gt 0 ] || [ -d "$KEPT" ] || { echo "no runs with a checkpoint under $RUNS, none kept in $KEPT" >&2; exit 1; }

# 0. and 1. the finished runs' logs and policies
if [ ${#runs[@]} -gt 0 ]; then
  log "$PY" recipes/keep_runs.py "${runs[@]%/checkpoint.pt}" --out "$KEPT" --finished-only ${FORCE:+--force}
  log "$PY" recipes/export_policy.py "${runs[@]%/checkpoint.pt}" --out "$POLICIES" --finished-only --skip-current --force
fi

# 2. each policy over the nine modes, JOBS at a time
policies=("$POLICIES"/*/*.pt)
name_of() { echo "$(basename "$(dirname "$1")")/$(basename "$1" .pt)"; }  # <task>/<preset>-s<seed>
todo=()
for p in "${policies[@]}"; do
  done_csv="$OUT/eval/$(name_of "$p")/episodes.csv"
  if [ -f "$done_csv" ] && ! [ "$p" -nt "$done_csv" ]; then echo "$p: evaluated ($done_csv), skipped"; else todo+=("$p"); fi
done
eval_one() {  # $1 = policy file
  local name; name=$(name_of "$1"); mkdir -p "$OUT/eval/$name"
  "$PY" recipes/eval_cvdmc.py --ckpt "$1" --looks "$LOOKS" --episodes "$EPISODES" --dmcgb-root "$ROOT" \
    ${MAX_STEPS:+--max-steps "$MAX_STEPS"} --out "$OUT/eval/$name" > "$OUT/eval/$name.log" 2>&1
}
export -f eval_one name_of
export PY LOOKS EPISODES ROOT MAX_STEPS OUT
if [ ${#todo[@]} -gt 0 ]; then
  printf '    %s\n' "for p in ${todo[*]}; do $PY recipes/eval_cvdmc.py --ckpt \$p --looks $LOOKS --episodes $EPISODES \\" \
    "    --dmcgb-root $ROOT ${MAX_STEPS:+--max-steps $MAX_STEPS }--out $OUT/eval/\$(basename \$(dirname \$p))/\$(basename \$p .pt); done  # $JOBS at a time" >> "$COMMANDS"
  printf '%s\n' "${todo[@]}" | xargs -P "$JOBS" -I{} bash -c 'eval_one "$0" || { echo "$0: eval failed, see its log" >&2; exit 255; }' {}
fi

# 3. the tables, curves and wall times
log "$PY" recipes/aggregate.py "$KEPT" "$OUT/eval" --out "$OUT" --band std --title "three-seed study"
log "$PY" recipes/keep_runs.py --out "$KEPT" --walltime "$OUT/walltime.md"
echo "wrote $POLICIES, $OUT (summary.md, final.csv, curves.png, walltime.md, commands.md)"
