# @package _global_
# SRM (Huang et al. 2022; DinoMini00/SMG src/algorithms/srm.py): DrQ's random shift, then spectrum random masking
# of the frames the critic and the actor read (the next frames are only shifted)
preset: srm
mask:
  kind: none
augment:
  shift: true
  kind: srm             # SpectrumRandomMask in place on pixels, after the shift
agent:
  consistency: none
  lmbda: 0.0
