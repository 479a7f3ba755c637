# @package _global_
# SMG w/ PAQC (Table 5): SMG with its Q-consistency replaced by PAQC (eq. 5), as PQDA runs it
defaults:
  - smg
  - _self_
preset: smg_paqc
agent:
  consistency: paqc     # a' = mu(SMG's view), the clean Q detached (PQDA's settings)
