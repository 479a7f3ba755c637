# walker-run: DMControl-GB action repeat
name: walker-run
action_repeat: 4  # physics steps per agent step
