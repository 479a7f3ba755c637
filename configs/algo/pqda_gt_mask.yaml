# Ablation (Table 5): PQDA with ground-truth masks from MuJoCo's segmentation render
name: pqda_gt_mask
mask: gt
shift: true
augment: fbda
consistency: paqc
lmbda: 1.0
