# walker-walk: DMControl-GB action repeat
name: walker-walk
action_repeat: 4  # physics steps per agent step
smg_mask_ratio: 0.06  # SMG's mask-ratio prior: scripts/smg.sh's --mask_percentage (its only task)
