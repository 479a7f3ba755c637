# cheetah-run: DMControl-GB action repeat
name: cheetah-run
action_repeat: 4  # physics steps per agent step
smg_mask_ratio: 0.042  # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
