# walker-stand: DMControl-GB action repeat
name: walker-stand
action_repeat: 4  # physics steps per agent step
