# @package _global_
# Ablation (Fig. 6): background-only replacement (SGQN style), no foreground jitter
preset: pqda_bg_only
mask:
  kind: gmm
augment:
  shift: true
  kind: bg_only
agent:
  consistency: paqc
  lmbda: 1.0
