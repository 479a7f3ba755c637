# @package _global_
# SODA (Hansen & Wang 2021; DMC-GB src/algorithms/soda.py): SAC on shifted frames plus a BYOL-style consistency
# between the clean frames and the overlay of a second crop, every 2 updates, on twice SAC's batch (256)
preset: soda
mask:
  kind: none
augment:
  shift: true
  kind: [shifted, overlay_shifted]  # pixels_aug = overlay(an independent shift of the stored frames)
agent:
  consistency: none     # SODA regularises the encoder, not the critic
  lmbda: 0.0
method:
  kind: soda            # method.kinds.soda: the projection/prediction heads and their loss
buffer:
  batch_size: ${pqda.mul:2,${agent.batch_size}}  # the buffer batch SODA's term reads: soda_batch_size 256 at DMC-GB's 128
