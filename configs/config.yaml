# PQDA / pixel-SAC training recipe: `python recipes/pqda_sac.py [algo=sac] [task=walker-walk] [budget=paper] ...`
# Every field's type, default and rule: the schema, torchrl_pqda/runner/config.py (TrainConfig). This file adds the
# registries of the nodes a run picks by name (mask.kind, augment.kind, method.kind); the groups then set final keys.
defaults:
  - schema                  # torchrl_pqda/runner/config.py: TrainConfig
  - _self_                  # the registries below
  - task: cartpole-swingup  # configs/task/*.yaml: env.task, env.action_repeat, the task's SMG prior
  - algo: pqda              # configs/algo/*.yaml: pqda (default), sac, drq, svea, soda, srm, sgqn, the paper's ablations
  - budget: cpu             # configs/budget/*.yaml: cpu (about an hour on a 2-core CPU), paper (DMC-GB: 500k agent steps), smoke

mask:
  kinds:                    # collection-time mask transforms (hydra _target_), one instance built per env worker
    gmm:                    # online foreground mask of mask.method (mog2: the paper's Gaussian mixture, eq. 1-2)
      _target_: torchrl_pqda.transforms.GMMMaskTransform
      method: ${mask.method}  # see mask.method
    gt:                     # ground truth from MuJoCo's segmentation render (the GT-Mask ablation, Table 5)
      _target_: torchrl_pqda.transforms.GTMaskTransform

augment:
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
      mask: attribution  # attribution (SGQN) or buffer (the stored GMM mask: sgqn_gmm)
      lr: 3e-4              # aux_lr (Adam of the attribution prediction)
      beta: 0.9             # aux_beta
      every: 2              # aux_update_freq
      separate: true        # stepped apart after SAC's step on a recomputed mask, its Adam over decoder and encoder
      seed: ${seed}         # the masked view's fill value
    smg:                    # SMG (agents/smg.py); DinoMini00/SMG src/arguments.py, scripts/smg.sh (walker-walk)
      _target_: torchrl_pqda.agents.smg.add_smg
      mask: learned  # learned (SMG) or buffer (the stored GMM mask: smg_gmm)
      recon_coef: 1.0       # recon_scale: |f * M + b * (1 - M) - s|
      mask_coef: 1.0        # mask_scale: (mean M - mask_ratio)^2 (learned mask only)
      back_coef: 2.0        # back_scale: the background model recovers the attribution view's image
      action_coef: 1.0      # action_scale: inverse dynamics through the (shared) encoder
      fore_coef: 0.1        # fore_scale: foreground consistency, augmented vs clean
      mask_ratio: 0.06       # mask_percentage (scripts/smg.sh's, walker-walk); configs/task/*.yaml set each task's
      mask_warmup: 1000     # agent updates before the mask-ratio term joins (smg.py: step > 1000)
      attrib_prob: 0.25     # consistency_aug: randint(0, 3) == 0 -> attribution view, else the overlay
      lr: 1e-3              # the auxiliary Adam (hard-coded in smg.py; --aux_lr 3e-4 is not read)
      beta: 0.9             # aux_beta
      every: 2              # aux_update_freq
      max_grad_norm: 100.0  # grad_clip_norm, on the auxiliary objective's gradient
      background: ${augment.background}  # the attribution view's natural images, as the augmentations'
      pool_size: ${augment.pool_size}    # see augment.pool_size
      seed: ${seed}         # the attribution view's images (seed) and the view choice (seed + 1)

hydra:
  run:
    dir: ${run_dir}/hydra
  sweep:                    # -m: the launcher's own files (multirun.yaml, submitit logs); each job writes to its run_dir
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
