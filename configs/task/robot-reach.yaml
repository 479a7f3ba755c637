# @package _global_
# robot-reach: our table-top gantry arm moves its gripper to a red target (torchrl_pqda/envs/robot.py); 50 steps
env:
  task: robot-reach
  action_repeat: 1      # agent steps per action; each already runs the reference's 20 MuJoCo substeps
method:
  kinds:
    smg:
      mask_ratio: 0.069 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
