# Ablation (Table 4, "SAC w/ PAQC"): PAQC without FBDA. The paper does not say what Aug(s) is then; we use
# a second, independent random shift of the frames (the weak augmentation every preset has).
name: sac_paqc
mask: none
shift: true
augment: shift        # pixels_aug = an independent random shift of the stored frames
consistency: paqc
lmbda: 1.0
