# @package _global_
# SMG w/ GMM-Mask (Tables 5, 6): SMG with its learned mask replaced by the GMM mask cached in the buffer, in the
# attribution view, the reconstruction and the foreground target; no mask head, no mask-ratio term
defaults:
  - smg
  - _self_
preset: smg_gmm
mask:
  kind: gmm             # GMMMaskTransform at collection, stored, shifted with the frames
method:
  kinds:
    smg:
      mask: buffer
