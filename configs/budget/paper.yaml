# @package _global_
# DMControl-GB's schedule as its code runs it (src/train.py with src/arguments.py's defaults). Its unit is the
# agent step, one env.step of action_repeat physics steps: --train_steps 500k is 500k agent steps, 2M physics
# frames at action repeat 4 (4M for cartpole at 8, 1M for finger at 2), although the papers write "500k frames".
# The recipe counts frames: each period below is DMC-GB's in agent steps times the action repeat.
collect:
  frames: ${pqda.mul:500000,${env.action_repeat}}  # 500k agent steps (--train_steps 500k)
  seed_frames: ${pqda.mul:1000,${env.action_repeat}}  # 1000 agent steps of random actions (--init_steps 1000)
  burst_updates: 1000   # then 1000 updates at once, then one per agent step (train.py's num_updates)
agent:
  batch_size: 128       # --batch_size 128
  encoder_layers: 11    # --num_shared_layers 11
  feature_dim: 100      # --projection_dim 100
  critic_first: true    # DMC-GB's update order: the critic steps before the actor's loss
  actor_projection: own # DMC-GB's actor: its own Linear+LayerNorm+tanh over the detached conv trunk
  next_action: online   # DMC-GB's TD target: the next action from online-encoder features
buffer:
  capacity: 500000      # every transition of the run (capacity=args.train_steps), on disk in the run dir
env:
  render_quality: standard  # dm_control's look, the benchmark's
eval:
  every_frames: ${pqda.mul:10000,${env.action_repeat}}  # every 10k agent steps (--eval_freq 10k)
  episodes: 30          # --eval_episodes 30; the final 100-episode evaluation is make eval-cvdmc EPISODES=100
checkpoint:
  every_frames: ${pqda.mul:100000,${env.action_repeat}}  # every 100k agent steps (--save_freq 100k)
