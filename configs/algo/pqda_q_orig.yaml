# Ablation (Table 5): PQDA with the buffer action on both sides (Q-orig, eq. 4)
name: pqda_q_orig
mask: gmm
shift: true
augment: fbda
consistency: q_orig
lmbda: 1.0
