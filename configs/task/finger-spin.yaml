# finger-spin: DMControl-GB action repeat
name: finger-spin
action_repeat: 2  # physics steps per agent step
