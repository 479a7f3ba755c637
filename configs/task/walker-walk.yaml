# @package _global_
# walker-walk: DMControl-GB action repeat
env:
  task: walker-walk
  action_repeat: 4      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.06  # SMG's mask-ratio prior: scripts/smg.sh's --mask_percentage (its only task)
