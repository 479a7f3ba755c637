# @package _global_
# A seconds-long run for tests: a few updates, one tiny evaluation, one checkpoint.
collect:
  frames: 96            # environment frames
  seed_frames: 48       # random-action frames before updates
  burst_updates: 0      # updates run at once when the seed frames are in
agent:
  batch_size: 8         # tiny batch
  encoder_layers: 4     # conv layers
  feature_dim: 50       # encoder feature size
  critic_first: true    # DMC-GB's three costly SAC details, as budget=paper, so the tests run them
  actor_projection: own # the actor's own projection of the conv trunk
  next_action: online   # the TD target's action from online-encoder features
buffer:
  capacity: 1000        # transitions
env:
  render_quality: fast  # fast software rendering
eval:
  every_frames: 96      # evaluate at the end
  episodes: 1           # one episode
checkpoint:
  every_frames: 48      # checkpoint twice
