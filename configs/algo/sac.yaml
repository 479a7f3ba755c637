# @package _global_
# SAC from pixels, no augmentation (Haarnoja et al.; DMControl-GB's SAC baseline: its sample() random-crops,
# but SAC renders at 84 px, the crop size, so the crop returns the frames unchanged)
preset: sac
mask:
  kind: none            # no foreground mask at collection
augment:
  shift: false          # no random shift
  kind: none            # no augmented view
agent:
  consistency: none     # plain SAC critic loss
  lmbda: 0.0            # unused
