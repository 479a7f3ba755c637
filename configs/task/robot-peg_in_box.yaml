# @package _global_
# robot-peg_in_box: the arm puts its held peg into a box (staged reward, paper Table 2; torchrl_pqda/envs/robot.py)
env:
  task: robot-peg_in_box
  action_repeat: 1      # agent steps per action; each already runs the reference's 20 MuJoCo substeps
method:
  kinds:
    smg:
      mask_ratio: 0.084 # SMG's mask-ratio prior: the ground-truth foreground share, measured (results/methods/gt_mask_fraction.md)
