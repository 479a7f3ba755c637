# DrQ-style SAC: random shift (pad 4) of the clean frames at sampling
name: drq
mask: none
shift: true
augment: none
consistency: none
lmbda: 0.0
