# @package _global_
# Ablation (Table 4, "SAC w/ PAQC"): PAQC without FBDA. The paper does not say what Aug(s) is then; we use
# a second, independent random shift of the frames (the weak augmentation every preset has).
preset: sac_paqc
mask:
  kind: none
augment:
  shift: true
  kind: shift           # pixels_aug = an independent random shift of the stored frames
agent:
  consistency: paqc
  lmbda: 1.0
