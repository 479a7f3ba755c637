# PQDA / pixel-SAC training recipe: `python recipes/pqda_sac.py [algo=sac] [task=walker-walk] [budget=paper] ...`
defaults:
  - task: cartpole-swingup  # configs/task/*.yaml: task name and its action repeat
  - algo: pqda              # configs/algo/*.yaml: pqda (default), sac, drq, svea, soda, srm, sgqn, the paper's ablations
  - budget: cpu             # configs/budget/*.yaml: cpu (about an hour on a 2-core CPU), paper (DMC-GB: 500k agent steps), smoke
  - _self_

seed: 0                     # train seed; the eval env uses seed + eval.seed_offset
device: auto                # auto (cuda if available), cpu, cuda, cuda:1, ...
precision: auto             # fp32 | bf16 | auto (bf16 where the hardware has it): the encoder in update, collection, eval
threads: 1                  # torch CPU threads: 2 ran 1.7x slower than 1 on 2 cores (bench/update_speed.py); null: 1/core, or cores/n_jobs in a joblib sweep
run_dir: runs/${algo.name}-${task.name}-s${seed}  # logs, checkpoint and buffer of this run
resume: false               # continue the run saved in run_dir (checkpoint + replay buffer); auto: if it has one (a requeued job)

env:
  task: ${task.name}        # dm_control "domain-task"
  action_repeat: ${task.action_repeat}  # physics steps per agent step (DMC-GB: cartpole 8, finger 2, else 4)
  frame_stack: 3            # stacked frames (CatFrames)
  image_size: 84            # rendered height and width
  render_quality: ${budget.render_quality}  # standard (benchmark look) or fast (not comparable with papers)

agent:
  encoder_layers: ${budget.encoder_layers}  # conv layers (4 SAC-AE/DrQ, 11 DMC-GB)
  num_filters: 32           # filters per conv layer
  feature_dim: ${budget.feature_dim}  # encoder feature size (50 SAC-AE/DrQ, 100 DMC-GB)
  hidden_dim: 1024          # actor/critic head width
  actor_lr: 1e-3            # Adam (0.9, 0.999)
  critic_lr: 1e-3           # Adam (0.9, 0.999); also steps the encoder
  alpha_lr: 1e-4            # Adam (0.5, 0.999)
  init_temperature: 0.1     # initial alpha
  gamma: 0.99               # discount
  critic_tau: 0.01          # target Q soft update
  encoder_tau: 0.05         # target encoder soft update
  actor_update_freq: 2      # actor and alpha step every N updates
  target_update_freq: 2     # target networks update every N updates
  consistency: ${algo.consistency}  # none | paqc (eq. 5) | q_orig (eq. 4) | svea
  lmbda: ${algo.lmbda}      # weight of the consistency term: L_critic = L_Q + lambda * L_cons
  detach_clean_q: ${oc.select:algo.detach_clean_q,true}  # Q(s, a) is the (detached) target side of L_PAQC (SGQN: false)
  detach_policy_action: true  # a' = mu(Aug(s)) sends no gradient to the actor
  reduce_heads: ${oc.select:algo.reduce_heads,mean}  # L_PAQC over the Q heads: mean (eq. 5) | sum (as L_Q, SVEA) | min
  clean_action: ${oc.select:algo.clean_action,buffer}  # L_PAQC's clean side: buffer Q(s, a) (eq. 5) | policy Q(s, mu(s)) (Thm 1)
  channels_last: true       # NHWC conv layout for the encoder (faster on CPU, fp32 and bf16)
  compile: false            # torch.compile the encoder: a 1.5 min first update here, then no faster
  aug_view: ${oc.select:algo.aug_view,pixels_aug}  # frames the consistency term reads: pixels_aug (sampling) or pixels_masked (SGQN, in the update)
  batch_size: ${oc.select:algo.sac_batch_size,null}  # rows of each batch the SAC loss uses (null: all; SODA: budget.batch_size of its 256)
  # DMControl-GB's SAC details (its src/algorithms/), its values by default; the other value of each is SAC-AE/DrQ's,
  # and this recipe's earlier defaults (docs/recipe.md: SAC details)
  init: dmcgb               # weights: dmcgb (orthogonal Linear, delta-orthogonal conv, zero bias) | torch (PyTorch's defaults)
  log_std_bounds: [-10, 2]  # the actor's log-std squashed by tanh into this range | null: TorchRL's biased softplus scale
  pixel_offset: 0.0         # encoder input = pixels / 255 + offset (DrQ/SAC-AE: -0.5)
  last_conv_relu: false     # a ReLU after the last conv (DrQ/SAC-AE: true)
  # DMC-GB's values of the next three cost update time (results/bench/sac_details.md): budget=paper sets them
  critic_first: ${budget.critic_first}  # true (DMC-GB): the actor loss after the critic's step | false: one backward for both
  actor_projection: ${budget.actor_projection}  # own (DMC-GB): the actor's Linear+LayerNorm+tanh over the detached conv trunk | shared: the critic's features
  next_action: ${budget.next_action}  # online (DMC-GB): the TD target's action from the online encoder (one more conv pass) | target

buffer:
  capacity: ${budget.buffer_capacity}  # transitions kept (capped at the run's); each frame stored once: 28 kB with masks at 84x84
  batch_size: ${oc.select:algo.batch_size,${budget.batch_size}}  # transitions per update (DMC-GB: 128; SODA: 256)
  scratch_dir: ${run_dir}/buffer_scratch  # memmap folder, on disk; the run uses its own subfolder, removed at exit
  prefetch: 2               # batches sampled (and augmented) ahead in a background thread; same seed, same batches

collect:
  frames: ${budget.frames}  # environment frames in total: agent steps x action repeat (DMC-GB's code counts agent steps)
  seed_frames: ${budget.seed_frames}  # frames of uniform random actions before the first update
  burst_updates: ${budget.burst_updates}  # updates run at once when the seed frames are in (DMC-GB: 1000), then utd per step
  frames_per_batch: 1       # agent steps per collector batch and worker
  workers: 1                # env processes (TorchRL MultiSyncCollector, each with its own mask model); 1: this process
  utd: 1.0                  # updates per agent step after the seed frames (DMC-GB: 1)

mask:
  kind: ${algo.mask}        # none, or a key of mask.kinds: the mask computed at collection and stored in the buffer
  method: colour_change     # GMMMaskTransform method: colour_change (default), colour, or mog2 (the paper's MOG2); results/masks/
  kinds:                    # collection-time mask transforms (hydra _target_), one instance built per env worker
    gmm:                    # online foreground mask of mask.method (mog2: the paper's Gaussian mixture, eq. 1-2)
      _target_: torchrl_pqda.transforms.GMMMaskTransform
      method: ${mask.method}  # see mask.method
    gt:                     # ground truth from MuJoCo's segmentation render (the GT-Mask ablation, Table 5)
      _target_: torchrl_pqda.transforms.GTMaskTransform
  report_every: 5           # every N evals: mask/iou, mask/fraction, a mask/examples image (a rollout with the ground truth; 0: off)
  report_steps: 200         # agent steps of that rollout (its mask model starts fresh); every eval logs mask/fraction_collected

augment:
  shift: ${algo.shift}      # DrQ random shift (pad 4) of pixels (+mask) and next pixels at sampling
  kind: ${algo.augment}     # none, a key of augment.kinds, or a list of keys (applied in order): the augmented views
  background: skimage       # skimage (11 bundled photographs; 5 more are held out as test videos), a folder of images / videos, or a _target_ node
  pool_size: 512            # background images/frames decoded into the in-memory pool
  motion: ${oc.select:algo.motion,null}  # background across the stack: static | per_frame | pan | video (clips); null: video for clips, else static
  overlay_alpha: 0.5        # RandomOverlay mixing weight (SVEA/SODA)
  on_stored: [shift, shifted]  # augmentations that read the stored frames (run before the shift, not after it)
  kinds:                    # replay-buffer augmentations (hydra _target_); each gets seed=seed+4 unless it sets one
    fbda:                   # eq. 3: jitter the foreground, replace the background
      _target_: torchrl_pqda.transforms.FBDATransform
      background: ${augment.background}  # see augment.background
      pool_size: ${augment.pool_size}    # see augment.pool_size
      motion: ${augment.motion}          # see augment.motion
    bg_only:                # background replaced, foreground kept (SGQN style; Fig. 6 ablation)
      _target_: torchrl_pqda.transforms.BackgroundReplace
      background: ${augment.background}  # see augment.background
      pool_size: ${augment.pool_size}    # see augment.pool_size
      motion: ${augment.motion}          # see augment.motion
    fg_jitter:              # foreground colour jitter, background kept (ablation)
      _target_: torchrl_pqda.transforms.ForegroundJitter
    overlay:                # (1 - a) * frames + a * natural image (SODA / SVEA)
      _target_: torchrl_pqda.transforms.RandomOverlay
      alpha: ${augment.overlay_alpha}    # see augment.overlay_alpha
      background: ${augment.background}  # see augment.background
      pool_size: ${augment.pool_size}    # see augment.pool_size
      motion: ${augment.motion}          # see augment.motion
    conv:                   # random 3x3 convolution per sample (DMC-GB's random_conv)
      _target_: torchrl_pqda.transforms.RandomConv
    shift:                  # an independent random shift of the stored frames (the sac_paqc ablation)
      _target_: torchrl_pqda.transforms.RandomShift
      in_keys: [pixels]     # the stored frames
      out_keys: [pixels_aug]  # written beside them
    shifted:                # the same, written as pixels_shifted (SODA's second crop, overlaid next)
      _target_: torchrl_pqda.transforms.RandomShift
      in_keys: [pixels]     # the stored frames
      out_keys: [pixels_shifted]  # written beside them
    overlay_shifted:        # the overlay of that second crop: SODA's augmented view
      _target_: torchrl_pqda.transforms.RandomOverlay
      in_keys: [pixels_shifted]  # from the shifted kind
      alpha: ${augment.overlay_alpha}    # see augment.overlay_alpha
      background: ${augment.background}  # see augment.background
      pool_size: ${augment.pool_size}    # see augment.pool_size
      motion: ${augment.motion}          # see augment.motion
    overlay_sgqn:           # SGQN's overlay of the (shifted) frames, read by its attribution predictor
      _target_: torchrl_pqda.transforms.RandomOverlay
      out_keys: [pixels_overlay]  # beside pixels_aug, which SGQN does not use
      alpha: ${augment.overlay_alpha}    # see augment.overlay_alpha
      background: ${augment.background}  # see augment.background
      pool_size: ${augment.pool_size}    # see augment.pool_size
      motion: ${augment.motion}          # see augment.motion
    srm:                    # SRM: a random ring of the frames' Fourier spectrum zeroed, in place, after the shift
      _target_: torchrl_pqda.transforms.SpectrumRandomMask
      p: 0.5                # DinoMini00/SMG random_mask_freq_v2: masked half the time, once per batch
      low_range: [0.0, 0.5]   # inner edge of the ring ~ U(0, 0.5) (fftfreq units), 2 decimals
      width_range: [0.0, 0.05]  # its width ~ U(0, 0.05), 2 decimals
      per_sample: false     # one draw per batch, as the reference

method:
  kind: ${oc.select:algo.method,none}  # none, or a key of method.kinds: what a method composes into the agent
  kinds:                    # functions agent -> ... (hydra _target_) adding views and auxiliary terms
    soda:                   # SODA (agents/soda.py); DMC-GB src/arguments.py
      _target_: torchrl_pqda.agents.soda.add_soda
      projection_dim: 100   # projection_dim
      lr: 3e-4              # aux_lr (Adam of SODA's objective): scripts/soda.sh passes 3e-4 (arguments.py's default: 1e-3)
      beta: 0.9             # aux_beta
      every: 2              # aux_update_freq
      tau: 0.005            # soda_tau: momentum of the target projection encoder
      separate: true        # stepped apart after SAC's step, its Adam over heads and shared trunk (soda_optimizer)
    sgqn:                   # SGQN (agents/sgqn.py); SuReLI/SGQN DMC/src/arguments.py, DMC/scripts/sgsac.sh
      _target_: torchrl_pqda.agents.sgqn.add_sgqn
      quantile: 0.98        # sgqn_quantile (the scripts'; argparse default 0.9)
      mask: ${oc.select:algo.sgqn_mask,attribution}  # attribution (SGQN) or buffer (the stored GMM mask: sgqn_gmm)
      lr: 3e-4              # aux_lr (Adam of the attribution prediction)
      beta: 0.9             # aux_beta
      every: 2              # aux_update_freq
      separate: true        # stepped apart after SAC's step on a recomputed mask, its Adam over decoder and encoder
      seed: ${seed}         # the masked view's fill value
    smg:                    # SMG (agents/smg.py); DinoMini00/SMG src/arguments.py, scripts/smg.sh (walker-walk)
      _target_: torchrl_pqda.agents.smg.add_smg
      mask: ${oc.select:algo.smg_mask,learned}  # learned (SMG) or buffer (the stored GMM mask: smg_gmm)
      recon_coef: 1.0       # recon_scale: |f * M + b * (1 - M) - s|
      mask_coef: 1.0        # mask_scale: (mean M - mask_ratio)^2 (learned mask only)
      back_coef: 2.0        # back_scale: the background model recovers the attribution view's image
      action_coef: 1.0      # action_scale: inverse dynamics through the (shared) encoder
      fore_coef: 0.1        # fore_scale: foreground consistency, augmented vs clean
      mask_ratio: ${oc.select:task.smg_mask_ratio,0.06}  # mask_percentage: per task (configs/task/*.yaml)
      mask_warmup: 1000     # agent updates before the mask-ratio term joins (smg.py: step > 1000)
      attrib_prob: 0.25     # consistency_aug: randint(0, 3) == 0 -> attribution view, else the overlay
      lr: 1e-3              # the auxiliary Adam (hard-coded in smg.py; --aux_lr 3e-4 is not read)
      beta: 0.9             # aux_beta
      every: 2              # aux_update_freq
      max_grad_norm: 100.0  # grad_clip_norm, on the auxiliary objective's gradient
      background: ${augment.background}  # the attribution view's natural images, as the augmentations'
      pool_size: ${augment.pool_size}    # see augment.pool_size
      seed: ${seed}         # the attribution view's images (seed) and the view choice (seed + 1)

eval:
  every_frames: ${budget.eval_every_frames}  # evaluate every N environment frames
  episodes: ${budget.eval_episodes}          # episodes per evaluation (deterministic policy)
  seed_offset: 42           # eval env seed = seed + 42 (DMC-GB)
  modes: []                 # extra test modes evaluated each time (e.g. [video_hard, color_hard])
  dmcgb_root: null          # DMC-GB data root: video_easy/, video_hard/, color_{easy,hard}.pt (`make data`); null: embedded defaults
  video_easy_dir: null      # clip folder of video_easy (overrides <dmcgb_root>/video_easy; null: root's or the held-out photos)
  video_hard_dir: null      # clip folder of video_hard (overrides <dmcgb_root>/video_hard)
  color_dir: null           # folder with color_easy.pt / color_hard.pt (overrides the root; null: root's or noise model)
  distracting_cs_dir: null  # clip folder of the distracting_cs looks' backgrounds (DAVIS 2017's JPEGImages/480p)
  save_video: false         # write an mp4 of the first eval episode
  probe_steps: 100          # invariance probe at each eval (torchrl_pqda/evaluation/probe.py): agent steps of its rollout; 0: off

logger:
  backend: csv              # csv | tensorboard | wandb (offline unless WANDB_MODE is set)
  project: torchrl-pqda     # wandb project (each run is named after run_dir, grouped as <preset>-<task>)
  log_every: 100            # log update metrics every N updates

checkpoint:
  every_frames: ${budget.checkpoint_every_frames}  # save checkpoint + replay buffer every N frames
  save_buffer: true         # include the replay buffer (needed to resume exactly; large on disk)

checks:
  max_abs_loss: 1e8         # stop when a loss term's magnitude passes this (diverged; sound runs stay below ~1e6); null: no bound

hydra:
  run:
    dir: ${run_dir}/hydra
  sweep:                    # -m: the launcher's own files (multirun.yaml, submitit logs); each job writes to its run_dir
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
