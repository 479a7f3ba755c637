# reacher-easy: DMControl-GB action repeat
name: reacher-easy
action_repeat: 4  # physics steps per agent step
smg_mask_ratio: 0.012  # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
