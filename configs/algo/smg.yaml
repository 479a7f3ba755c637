# @package _global_
# SMG (Zhang et al. 2024; DinoMini00/SMG src/algorithms/smg.py): DrQ's shift; separated foreground/background
# models with a learned mask, trained by their own objective; Q-consistency on SMG's view (agents/smg.py).
# The batch is the budget's, as for every preset (SMG's arguments.py default is 64: agent.batch_size=64).
preset: smg
mask:
  kind: none            # the mask is learned (SMG's foreground decoder), not stored
augment:
  shift: true           # sample_drq: a random shift of the frames and of the next frames
  kind: overlay_sgqn    # pixels_overlay: the overlay half of SMG's consistency view
agent:
  consistency: q_orig   # 0.5 * (mse(Q1(s^, a), sg Q1(s, a)) + mse(Q2(s^, a), sg Q2(s, a))): eq. 4, buffer action
  lmbda: 1.0            # consistency_scale 0.5 on the sum over the two heads = 1 on their mean
  aug_view: pixels_smg  # SMG's consistency view (attribution or overlay), written in the update
method:
  kind: smg             # method.kinds.smg
  kinds:
    smg:
      mask: learned
