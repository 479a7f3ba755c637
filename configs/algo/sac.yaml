# SAC from pixels, no augmentation (Haarnoja et al.; DMControl-GB's SAC baseline: its sample() random-crops,
# but SAC renders at 84 px, the crop size, so the crop returns the frames unchanged)
name: sac
mask: none            # no foreground mask at collection
shift: false          # no random shift
augment: none         # no augmented view
consistency: none     # plain SAC critic loss
lmbda: 0.0            # unused
