# walker-walk: DMControl-GB action repeat
name: walker-walk
action_repeat: 4  # physics steps per agent step
