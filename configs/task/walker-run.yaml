# walker-run: DMControl-GB action repeat
name: walker-run
action_repeat: 4  # physics steps per agent step
smg_mask_ratio: 0.071  # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
