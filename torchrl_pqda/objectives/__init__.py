"""Losses: pixel SAC with the encoder outside the loss, and PAQC (eq. 5)."""

from torchrl_pqda.objectives.paqc import PAQCLoss
from torchrl_pqda.objectives.pixel_sac import PixelSACLoss

__all__ = ["PAQCLoss", "PixelSACLoss"]
