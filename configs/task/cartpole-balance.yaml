# cartpole-balance: DMControl-GB action repeat
name: cartpole-balance
action_repeat: 8  # physics steps per agent step
