# @package _global_
# SVEA (Hansen et al. 2021) with random convolution, as DMC-GB's src/algorithms/svea.py runs it (random_conv is
# hard-coded there): random shift + random conv, joint clean/augmented critic loss. algo=svea is the overlay variant
preset: svea_conv
mask:
  kind: none
augment:
  shift: true
  kind: conv            # a random 3x3 convolution per sample (DMC-GB's random_conv)
agent:
  consistency: svea     # Q(Aug(s), a) regresses to the clean TD target
  lmbda: 1.0            # SVEA alpha = beta = 0.5 on the concatenated batch == equal weights here
