# @package _global_
# DrQ-style SAC: random shift (pad 4) of the clean frames at sampling
preset: drq
mask:
  kind: none
augment:
  shift: true
  kind: none
agent:
  consistency: none
  lmbda: 0.0
