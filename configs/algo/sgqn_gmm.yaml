# @package _global_
# SGQN w/ GMM-Mask (Tables 5, 6): SGQN with its attribution mask replaced by the GMM mask cached in the buffer,
# in the masked view and as the prediction target; no attribution is computed
preset: sgqn_gmm
mask:
  kind: gmm             # GMMMaskTransform at collection, stored, shifted with the frames
augment:
  shift: true
  kind: overlay_sgqn
agent:
  consistency: q_orig
  lmbda: 1.0
  detach_clean_q: false
  aug_view: pixels_masked
method:
  kind: sgqn
  kinds:
    sgqn:
      mask: buffer
