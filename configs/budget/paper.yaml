# The paper / DMControl-GB scale: 500k frames, standard rendering, 100-episode final eval by eval_cvdmc.
frames: 500000              # environment frames
seed_frames: 1000           # random-action frames before updates
batch_size: 128             # DMC-GB batch
buffer_capacity: 500000     # transitions (about 64 GB of memmap at 84x84x9; set buffer.scratch_dir)
render_quality: standard    # dm_control's look, the benchmark's
eval_every_frames: 10000    # DMC-GB: every 10k
eval_episodes: 10           # episodes per periodic evaluation
checkpoint_every_frames: 50000
