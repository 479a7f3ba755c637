#!/usr/bin/env bash
# Every command of the README, run in its smallest form (the smoke budget, one episode, a few steps), from the
# repository root: does it work as written, and how long it takes. Writes a markdown table (command | smallest
# form | exit | seconds | last line) to $OUT (default runs/readme/commands.md); runs go under runs/readme/.
#   recipes/readme_commands.sh
#   DMCGB_ROOT=../shared/data/dmcgb OUT=results/reliability/readme_commands.md recipes/readme_commands.sh
# make test is left out (CI runs it: .ci/run); make train's install step is a no-op once .venv exists.
set -u
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
DMCGB_ROOT=${DMCGB_ROOT:-data/dmcgb}
OUT=${OUT:-runs/readme/commands.md}
R=runs/readme
rm -rf "$R/runs" "$R/policies" "$R/probe" "$R/aggregate" "$R/eval" "$R/logs" "$R/example"
mkdir -p "$R/logs" "$(dirname "$OUT")"
SMOKE="budget=smoke augment.pool_size=8"
rows=()
i=0

try() {  # $1 = the README's command, $2 = its smallest form
  i=$((i + 1))
  local log="$R/logs/$i.log" t0 rc secs last
  t0=$(date +%s.%N)
  bash -c "$2" > "$log" 2>&1
  rc=$?
  secs=$(echo "$(date +%s.%N) - $t0" | bc)
  last=$(grep -v '^\s*$' "$log" | tail -n 1 | cut -c1-140 | sed 's/|/\\|/g')
  rows+=("| \`$1\` | \`$2\` | $rc | $(printf '%.0f' "$secs") | $last |")
  echo "[$i] rc=$rc ${secs%.*} s: $1"
}

try "make train" "make train ARGS='$SMOKE run_dir=$R/runs/pqda-cartpole-swingup-s0'"
try "python recipes/pqda_sac.py algo=sac task=walker-walk budget=paper seed=1" \
  "$PY recipes/pqda_sac.py algo=sac task=walker-walk budget=paper seed=1 collect.frames=4080 collect.burst_updates=2 buffer.capacity=1100 eval.every_frames=4080 eval.episodes=1 checkpoint.every_frames=4080 run_dir=$R/runs/sac-walker-walk-s1"
try "python recipes/pqda_sac.py 'eval.looks=[color_hard,video_hard]'" \
  "$PY recipes/pqda_sac.py 'eval.looks=[color_hard,video_hard]' $SMOKE run_dir=$R/runs/looks"
try "python recipes/pqda_sac.py 'eval.looks=[video_hard]' eval.dmcgb_root=data/dmcgb" \
  "$PY recipes/pqda_sac.py 'eval.looks=[video_hard]' eval.dmcgb_root=$DMCGB_ROOT $SMOKE run_dir=$R/runs/dmcgb"
try "python recipes/pqda_sac.py augment.motion=per_frame" \
  "$PY recipes/pqda_sac.py augment.motion=per_frame $SMOKE run_dir=$R/runs/per_frame"
try "python recipes/pqda_sac.py agent.reduce_heads=sum agent.clean_action=policy" \
  "$PY recipes/pqda_sac.py agent.reduce_heads=sum agent.clean_action=policy $SMOKE run_dir=$R/runs/paqc"
try "python recipes/pqda_sac.py eval.probe_rollouts=5" \
  "$PY recipes/pqda_sac.py eval.probe_rollouts=2 eval.probe_steps=4 $SMOKE run_dir=$R/runs/probe_rollouts"
try "python recipes/pqda_sac.py resume=true" \
  "$PY recipes/pqda_sac.py resume=true $SMOKE collect.frames=144 run_dir=$R/runs/pqda-cartpole-swingup-s0"
try "make sweep SEEDS=0,1,2 ALGOS=sac,pqda TASKS=cartpole-swingup" \
  "make sweep SEEDS=0,1 ALGOS=sac,pqda TASKS=cartpole-swingup SWEEP=readme/sweep ARGS='$SMOKE'"
try "make eval-cvdmc CKPT=\"runs/*/checkpoint.pt\" DMCGB_ROOT=data/dmcgb EPISODES=30" \
  "make eval-cvdmc CKPT='$R/sweep/*/checkpoint.pt' DMCGB_ROOT=$DMCGB_ROOT EPISODES=1 SWEEP=readme/sweep ARGS='--max-steps 5'"
try "make eval-cvdmc CKPT=results/policies/cartpole-swingup/pqda-s0.pt EPISODES=30" \
  "make eval-cvdmc CKPT=results/policies/cartpole-swingup/pqda-s0.pt EPISODES=1 EVAL_OUT=$R/eval ARGS='--max-steps 5'"
try "python recipes/export_policy.py runs/pqda-cartpole-swingup-s0 --out runs/policies --name pqda-s0.pt" \
  "$PY recipes/export_policy.py $R/runs/pqda-cartpole-swingup-s0 --out $R/policies --name pqda-s0.pt"
try "python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --out runs/probe" \
  "$PY -m bench.invariance_probe results/policies/cartpole-swingup/pqda-s0.pt --steps 8 --out $R/probe"
try "python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --looks video_hard --rollouts 10 --out runs/probe" \
  "$PY -m bench.invariance_probe results/policies/cartpole-swingup/pqda-s0.pt --looks video_hard --rollouts 2 --steps 8 --out $R/probe"
try "make aggregate" "make aggregate SWEEP=readme/sweep AGG_OUT=$R/aggregate"
mkdir -p "$R/example"
awk '/^```python/{f=1;next}/^```/{f=0}f' README.md > "$R/example/example.py"
try "the README's Python example, pasted into a file" "cd $R/example && ../../../$PY example.py"

{
  echo "\`$0\` ($(date -u +%F), commit $(git rev-parse --short HEAD), DMCGB_ROOT=$DMCGB_ROOT): each README command in"
  echo "its smallest form, from the repository root; exit status, wall seconds on this machine, the last line it printed."
  echo
  echo "| README command | smallest form | exit | s | last line |"
  echo "|---|---|---:|---:|---|"
  printf '%s\n' "${rows[@]}"
} > "$OUT"
echo "wrote $OUT"
