# Ablation (Fig. 6): background-only replacement (SGQN style), no foreground jitter
name: pqda_bg_only
mask: gmm
shift: true
augment: bg_only
consistency: paqc
lmbda: 1.0
