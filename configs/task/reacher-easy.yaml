# reacher-easy: DMControl-GB action repeat
name: reacher-easy
action_repeat: 4  # physics steps per agent step
