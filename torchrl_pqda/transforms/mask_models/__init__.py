"""Per-environment background models behind :class:`~torchrl_pqda.transforms.gmm_mask.GMMMaskTransform`.

Each model sees the frames of one environment, in order, as ``[H, W, C]`` uint8 numpy arrays, and returns a
``[H, W]`` uint8 foreground mask with values ``{0, 1}`` (its ``apply`` method). One file per method.
"""

from torchrl_pqda.transforms.mask_models.colour_change import ColourChangeModel
from torchrl_pqda.transforms.mask_models.colour_motion import ColourMotionModel
from torchrl_pqda.transforms.mask_models.mog2 import MOG2Model, MOG2Params, ShadowHandling

__all__ = ["ColourChangeModel", "ColourMotionModel", "MOG2Model", "MOG2Params", "ShadowHandling"]
