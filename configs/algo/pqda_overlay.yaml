# Ablation (Fig. 6): random overlay instead of FBDA, with PAQC
name: pqda_overlay
mask: none
shift: true
augment: overlay
consistency: paqc
lmbda: 1.0
