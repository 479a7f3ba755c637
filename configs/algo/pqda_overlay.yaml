# @package _global_
# Ablation (Fig. 6): random overlay instead of FBDA, with PAQC
preset: pqda_overlay
mask:
  kind: none
augment:
  shift: true
  kind: overlay
agent:
  consistency: paqc
  lmbda: 1.0
