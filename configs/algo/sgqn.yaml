# @package _global_
# SGQN (Bertoin et al. 2022; SuReLI/SGQN DMC/src/algorithms/sgsac.py): DrQ's shift; Q-consistency between the
# frames and their attribution-masked copy; attribution prediction from overlaid frames (agents/sgqn.py)
preset: sgqn
mask:
  kind: none
augment:
  shift: true
  kind: overlay_sgqn    # pixels_overlay: what the attribution predictor reads
agent:
  consistency: q_orig   # buffer action on both sides: 0.5 * (mse(Q1, Q1m) + mse(Q2, Q2m)) (eq. 4)
  lmbda: 1.0            # the reference adds that term with weight 1
  detach_clean_q: false # the reference differentiates both sides
  aug_view: pixels_masked  # the masked frames, written in the update
method:
  kind: sgqn
  kinds:
    sgqn:
      mask: attribution
