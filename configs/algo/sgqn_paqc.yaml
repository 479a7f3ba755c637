# @package _global_
# SGQN w/ PAQC (Table 5): SGQN with its Q-consistency replaced by PAQC (eq. 5), as PQDA runs it
preset: sgqn_paqc
mask:
  kind: none
augment:
  shift: true
  kind: overlay_sgqn
agent:
  consistency: paqc     # a' = mu(masked frames), the clean Q detached (PQDA's settings)
  lmbda: 1.0
  detach_clean_q: true
  aug_view: pixels_masked
method:
  kind: sgqn
  kinds:
    sgqn:
      mask: attribution
