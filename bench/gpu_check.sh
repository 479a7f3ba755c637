#!/usr/bin/env bash
# On a CUDA machine: the update bench in fp32 and bf16 on the GPU (round-robin, same run), the end-to-end loop,
# and a 5-minute training run (precision=auto) with its log. Everything goes under the output folder.
#
#   bench/gpu_check.sh [OUTPUT_DIR]        # default results/gpu; PYTHON=... to pick the interpreter
#
# About 10 minutes: the update bench ~2, the end to end ~2, the training 5 (killed at 5 minutes by design).
set -uo pipefail
cd "$(dirname "$0")/.."
RESULTS=${1:-results/gpu}
PY=${PYTHON:-python}
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH} MALLOC_MMAP_THRESHOLD_=4000000000 MUJOCO_GL=${MUJOCO_GL:-egl}
mkdir -p "$RESULTS"
if ! $PY -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 1)"; then
  echo "gpu_check: torch sees no CUDA device; nothing run" | tee "$RESULTS/NOT_RUN.txt"
  exit 1
fi
{ nvidia-smi; $PY -c "import torch; print('torch', torch.__version__, 'cuda', torch.version.cuda)"; } \
  > "$RESULTS/device.txt" 2>&1
status=0
# 1. updates: fp32 (NCHW) against bf16 + channels-last, each preset, plus the encoder alone and the bound
$PY -m bench.update_speed --device cuda --precision bf16 --rounds 20 --e2e-steps 0 --out "$RESULTS/update" \
  > "$RESULTS/update.log" 2>&1 || status=1
# 2. end to end (collect with masks, store, sample + augment, update): fp32 against bf16, pqda, the cpu budget
$PY -m bench.update_speed --device cuda --precision bf16 --rounds 1 --skip-naive --e2e-steps 64 --e2e-threads 0 \
  --out "$RESULTS/end_to_end" > "$RESULTS/end_to_end.log" 2>&1 || status=1
# 3. five minutes of training (default preset and budget, precision=auto: bf16 on a GPU that has it)
timeout -s INT 300 $PY recipes/pqda_sac.py device=cuda precision=auto run_dir="$RESULTS/train_5min" \
  eval.every_frames=2000 checkpoint.save_buffer=false > "$RESULTS/train_5min.log" 2>&1
rc=$?
[ "$rc" -eq 0 ] || [ "$rc" -eq 124 ] || [ "$rc" -eq 130 ] || status=1  # 124/130: stopped at 5 minutes
tail -c 2000 "$RESULTS/train_5min.log" | tr '\r' '\n' | tail -n 5
echo "gpu_check: wrote $RESULTS (status $status)"
exit $status
