# @package _global_
# Ablation (Table 5): PQDA with the buffer action on both sides (Q-orig, eq. 4)
preset: pqda_q_orig
mask:
  kind: gmm
augment:
  shift: true
  kind: fbda
agent:
  consistency: q_orig
  lmbda: 1.0
