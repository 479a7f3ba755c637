# @package _global_
# walker-run: DMControl-GB action repeat
env:
  task: walker-run
  action_repeat: 4      # physics steps per agent step
method:
  kinds:
    smg:
      mask_ratio: 0.071 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
