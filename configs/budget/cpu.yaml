# A budget a 2-core CPU finishes in about an hour (see README for the measured time and return).
frames: 40000               # environment frames (5k agent steps at action repeat 8)
seed_frames: 1000           # random-action frames before updates (DMC-GB: 1000 steps)
batch_size: 64              # half of DMC-GB's 128: twice the updates per CPU-hour
buffer_capacity: 100000     # transitions
render_quality: fast        # fast software rendering: not comparable with published numbers
eval_every_frames: 4000     # evaluation period in frames (a curve point every 500 agent steps)
eval_episodes: 5            # episodes per evaluation
checkpoint_every_frames: 10000
