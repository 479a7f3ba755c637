# cheetah-run: DMControl-GB action repeat
name: cheetah-run
action_repeat: 4  # physics steps per agent step
