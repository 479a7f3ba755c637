"""Transforms: collection-time masks (env side) and sampling-time augmentations (replay-buffer side)."""

from torchrl_pqda.transforms.attribution_augmentation import AttributionAugmentation
from torchrl_pqda.transforms.fbda import FBDATransform
from torchrl_pqda.transforms.fbda_ablations import BackgroundReplace, ForegroundJitter
from torchrl_pqda.transforms.gmm_mask import GMMMaskTransform
from torchrl_pqda.transforms.gt_mask import GTMaskTransform
from torchrl_pqda.transforms.random_conv import RandomConv
from torchrl_pqda.transforms.random_overlay import RandomOverlay
from torchrl_pqda.transforms.random_shift import RandomShift
from torchrl_pqda.transforms.sampling import SamplingTransform
from torchrl_pqda.transforms.sgqn_view import SGQNMaskedView
from torchrl_pqda.transforms.srm import SpectrumRandomMask
from torchrl_pqda.transforms.view_choice import RandomViewChoice

__all__ = [
    "AttributionAugmentation",
    "BackgroundReplace",
    "FBDATransform",
    "ForegroundJitter",
    "GMMMaskTransform",
    "GTMaskTransform",
    "RandomConv",
    "RandomOverlay",
    "RandomShift",
    "RandomViewChoice",
    "SGQNMaskedView",
    "SamplingTransform",
    "SpectrumRandomMask",
]
