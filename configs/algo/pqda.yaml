# @package _global_
# PQDA (this paper): GMM masks at collection, FBDA + random shift at sampling, PAQC (eq. 5)
preset: pqda
mask:
  kind: gmm             # GMMMaskTransform at collection, stored in the buffer
augment:
  shift: true           # random shift of pixels and mask together
  kind: fbda            # eq. 3: jitter the foreground, replace the background
agent:
  consistency: paqc     # eq. 5 with a' = mu(Aug(s))
  lmbda: 1.0            # L_critic = L_Q + lambda * L_PAQC (the paper does not give lambda; 1 is our choice)
