# @package _global_
# What a 2-core CPU finishes in about an hour here (results/learning/README.md: time and return); not the papers' scale.
collect:
  frames: 40000         # environment frames (5k agent steps at action repeat 8)
  seed_frames: 1000     # random-action frames before updates (125 agent steps at action repeat 8)
  burst_updates: 0      # updates run at once when the seed frames are in (paper: 1000)
agent:
  batch_size: 64        # half of DMC-GB's 128: twice the updates per CPU-hour
  encoder_layers: 4     # conv layers (SAC-AE/DrQ; DMC-GB 11)
  feature_dim: 50       # encoder feature size (SAC-AE/DrQ; DMC-GB 100)
  critic_first: false   # one backward for critic and actor (DMC-GB's order costs update time; paper: true)
  actor_projection: shared  # the actor reads the critic's features (paper: own, DMC-GB's)
  next_action: target   # the TD target's action from target-encoder features (paper: online, DMC-GB's)
buffer:
  capacity: 100000      # transitions
env:
  render_quality: fast  # fast software rendering: not comparable with published numbers
eval:
  every_frames: 4000    # evaluation period in frames (a curve point every 500 agent steps)
  episodes: 5           # episodes per evaluation
checkpoint:
  every_frames: 10000
