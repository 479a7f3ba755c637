task:
  name: cartpole-swingup
  action_repeat: 8
algo:
  name: sac
  mask: none
  shift: false
  augment: none
  consistency: none
  lmbda: 0.0
budget:
  frames: 40000
  seed_frames: 1000
  burst_updates: 0
  batch_size: 64
  buffer_capacity: 100000
  render_quality: fast
  eval_every_frames: 4000
  eval_episodes: 5
  checkpoint_every_frames: 10000
  encoder_layers: 4
  feature_dim: 50
  critic_first: false
  actor_projection: shared
  next_action: target
seed: 1
device: auto
precision: fp32
threads: 1
run_dir: runs/parity-fp32/sac-s1
resume: false
env:
  task: ${task.name}
  action_repeat: ${task.action_repeat}
  frame_stack: 3
  image_size: 84
  render_quality: ${budget.render_quality}
agent:
  encoder_layers: ${budget.encoder_layers}
  num_filters: 32
  feature_dim: ${budget.feature_dim}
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
  consistency: ${algo.consistency}
  lmbda: ${algo.lmbda}
  detach_clean_q: ${oc.select:algo.detach_clean_q,true}
  detach_policy_action: true
  reduce_heads: mean
  channels_last: true
  compile: false
  aug_view: ${oc.select:algo.aug_view,pixels_aug}
  batch_size: ${oc.select:algo.sac_batch_size,null}
  init: dmcgb
  log_std_bounds:
  - -10
  - 2
  pixel_offset: 0.0
  last_conv_relu: false
  critic_first: ${budget.critic_first}
  actor_projection: ${budget.actor_projection}
  next_action: ${budget.next_action}
buffer:
  capacity: ${budget.buffer_capacity}
  batch_size: ${oc.select:algo.batch_size,${budget.batch_size}}
  scratch_dir: ${run_dir}/buffer_scratch
  prefetch: 2
collect:
  frames: ${budget.frames}
  seed_frames: ${budget.seed_frames}
  burst_updates: ${budget.burst_updates}
  frames_per_batch: 1
  utd: 1.0
mask:
  kind: ${algo.mask}
  method: colour_change
  kinds:
    gmm:
      _target_: torchrl_pqda.transforms.GMMMaskTransform
      method: ${mask.method}
    gt:
      _target_: torchrl_pqda.transforms.GTMaskTransform
  report_every: 5
  report_steps: 200
augment:
  shift: ${algo.shift}
  kind: ${algo.augment}
  background: skimage
  pool_size: 512
  overlay_alpha: 0.5
  on_stored:
  - shift
  - shifted
  kinds:
    fbda:
      _target_: torchrl_pqda.transforms.FBDATransform
      background: ${augment.background}
      pool_size: ${augment.pool_size}
    bg_only:
      _target_: torchrl_pqda.transforms.BackgroundReplace
      background: ${augment.background}
      pool_size: ${augment.pool_size}
    fg_jitter:
      _target_: torchrl_pqda.transforms.ForegroundJitter
    overlay:
      _target_: torchrl_pqda.transforms.RandomOverlay
      alpha: ${augment.overlay_alpha}
      background: ${augment.background}
      pool_size: ${augment.pool_size}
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
      alpha: ${augment.overlay_alpha}
      background: ${augment.background}
      pool_size: ${augment.pool_size}
    overlay_sgqn:
      _target_: torchrl_pqda.transforms.RandomOverlay
      out_keys:
      - pixels_overlay
      alpha: ${augment.overlay_alpha}
      background: ${augment.background}
      pool_size: ${augment.pool_size}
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
  kind: ${oc.select:algo.method,none}
  kinds:
    soda:
      _target_: torchrl_pqda.agents.soda.add_soda
      projection_dim: 100
      lr: 0.001
      beta: 0.9
      every: 2
      tau: 0.005
    sgqn:
      _target_: torchrl_pqda.agents.sgqn.add_sgqn
      quantile: 0.98
      mask: ${oc.select:algo.sgqn_mask,attribution}
      lr: 0.0003
      beta: 0.9
      every: 2
      seed: ${seed}
    smg:
      _target_: torchrl_pqda.agents.smg.add_smg
      mask: ${oc.select:algo.smg_mask,learned}
      recon_coef: 1.0
      mask_coef: 1.0
      back_coef: 2.0
      action_coef: 1.0
      fore_coef: 0.1
      mask_ratio: 0.06
      mask_warmup: 1000
      attrib_prob: 0.25
      lr: 0.001
      beta: 0.9
      every: 2
      max_grad_norm: 100.0
      background: ${augment.background}
      pool_size: ${augment.pool_size}
      seed: ${seed}
eval:
  every_frames: ${budget.eval_every_frames}
  episodes: ${budget.eval_episodes}
  seed_offset: 42
  modes: []
  dmcgb_root: null
  video_easy_dir: null
  video_hard_dir: null
  color_dir: null
  save_video: false
logger:
  backend: csv
  project: torchrl-pqda
  log_every: 100
checkpoint:
  every_frames: 4000
  save_buffer: true
checks:
  max_abs_loss: 100000000.0
