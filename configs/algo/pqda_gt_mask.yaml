# @package _global_
# Ablation (Table 5): PQDA with ground-truth masks from MuJoCo's segmentation render
preset: pqda_gt_mask
mask:
  kind: gt
augment:
  shift: true
  kind: fbda
agent:
  consistency: paqc
  lmbda: 1.0
