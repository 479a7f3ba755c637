# ball_in_cup-catch: DMControl-GB action repeat
name: ball_in_cup-catch
action_repeat: 4  # physics steps per agent step
