preset: pqda
seed: 1
device: auto
precision: auto
threads: 2
run_dir: runs/diag/fbda_svea/pqda-s1
resume: false
env:
  task: cartpole-swingup
  action_repeat: 8
  frame_stack: 3
  image_size: 84
  render_quality: fast
agent:
  encoder_layers: 4
  num_filters: 32
  feature_dim: 50
  hidden_dim: 1024
  actor_lr: 0.001
  critic_lr: 0.001
  alpha_lr: 0.0001
  init_temperature: 0.1
  gamma: 0.99
  critic_tau: 0.01
  encoder_tau: 0.05
  actor_update_freq: 2
  target_update_freq: 2
  consistency: svea
  lmbda: 1.0
  detach_clean_q: true
  detach_policy_action: true
  reduce_heads: mean
  clean_action: buffer
  channels_last: true
  compile: false
  batch_size: 64
  init: dmcgb
  log_std_bounds:
  - -10.0
  - 2.0
  pixel_offset: 0.0
  last_conv_relu: false
  critic_first: false
  actor_projection: shared
  next_action: target
  aug_view: pixels_aug
buffer:
  capacity: 100000
  batch_size: 64
  scratch_dir: runs/diag/fbda_svea/pqda-s1/buffer_scratch
  prefetch: 2
collect:
  frames: 100000
  seed_frames: 1000
  burst_updates: 0
  frames_per_batch: 1
  workers: 1
  utd: 1.0
mask:
  kind: gmm
  method: colour_change
  report_every: 5
  report_steps: 200
  kinds:
    gmm:
      _target_: torchrl_pqda.transforms.GMMMaskTransform
      method: colour_change
    gt:
      _target_: torchrl_pqda.transforms.GTMaskTransform
augment:
  shift: true
  kind: fbda
  background: skimage
  pool_size: 512
  motion: null
  overlay_alpha: 0.5
  on_stored:
  - shift
  - shifted
  kinds:
    fbda:
      _target_: torchrl_pqda.transforms.FBDATransform
      background: skimage
      pool_size: 512
      motion: null
    bg_only:
      _target_: torchrl_pqda.transforms.BackgroundReplace
      background: skimage
      pool_size: 512
      motion: null
    fg_jitter:
      _target_: torchrl_pqda.transforms.ForegroundJitter
    overlay:
      _target_: torchrl_pqda.transforms.RandomOverlay
      alpha: 0.5
      background: skimage
      pool_size: 512
      motion: null
    conv:
      _target_: torchrl_pqda.transforms.RandomConv
    shift:
      _target_: torchrl_pqda.transforms.RandomShift
      in_keys:
      - pixels
      out_keys:
      - pixels_aug
    shifted:
      _target_: torchrl_pqda.transforms.RandomShift
      in_keys:
      - pixels
      out_keys:
      - pixels_shifted
    overlay_shifted:
      _target_: torchrl_pqda.transforms.RandomOverlay
      in_keys:
      - pixels_shifted
      alpha: 0.5
      background: skimage
      pool_size: 512
      motion: null
    overlay_sgqn:
      _target_: torchrl_pqda.transforms.RandomOverlay
      out_keys:
      - pixels_overlay
      alpha: 0.5
      background: skimage
      pool_size: 512
      motion: null
    srm:
      _target_: torchrl_pqda.transforms.SpectrumRandomMask
      p: 0.5
      low_range:
      - 0.0
      - 0.5
      width_range:
      - 0.0
      - 0.05
      per_sample: false
method:
  kind: none
  kinds:
    soda:
      _target_: torchrl_pqda.agents.soda.add_soda
      projection_dim: 100
      lr: 0.0003
      beta: 0.9
      every: 2
      tau: 0.005
      separate: true
    sgqn:
      _target_: torchrl_pqda.agents.sgqn.add_sgqn
      quantile: 0.98
      mask: attribution
      lr: 0.0003
      beta: 0.9
      every: 2
      separate: true
      seed: 1
    smg:
      _target_: torchrl_pqda.agents.smg.add_smg
      mask: learned
      recon_coef: 1.0
      mask_coef: 1.0
      back_coef: 2.0
      action_coef: 1.0
      fore_coef: 0.1
      mask_ratio: 0.014
      mask_warmup: 1000
      attrib_prob: 0.25
      lr: 0.001
      beta: 0.9
      every: 2
      max_grad_norm: 100.0
      background: skimage
      pool_size: 512
      seed: 1
eval:
  every_frames: 4000
  episodes: 5
  seed_offset: 42
  looks:
  - video_hard
  look_modules: []
  dmcgb_root: ../shared/data/dmcgb
  video_easy_dir: null
  video_hard_dir: null
  color_dir: null
  distracting_cs_dir: null
  save_video: false
  probe_steps: 100
logger:
  backend: csv
  project: torchrl-pqda
  log_every: 100
checkpoint:
  every_frames: 4000
  save_buffer: true
checks:
  max_abs_loss: 100000000.0
