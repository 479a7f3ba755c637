# @package _global_
# SVEA (Hansen et al. 2021) with random overlay, the paper's "SVEA (overlay)": random shift + overlay, joint
# clean/augmented critic loss. DMC-GB's code runs random conv instead: algo=svea_conv
preset: svea
mask:
  kind: none
augment:
  shift: true
  kind: overlay         # (1 - a) * obs + a * natural image, a = augment.overlay_alpha
agent:
  consistency: svea     # Q(Aug(s), a) regresses to the clean TD target
  lmbda: 1.0            # SVEA alpha = beta = 0.5 on the concatenated batch == equal weights here
