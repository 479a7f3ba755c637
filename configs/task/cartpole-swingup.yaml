# cartpole-swingup: DMControl-GB action repeat
name: cartpole-swingup
action_repeat: 8  # physics steps per agent step
