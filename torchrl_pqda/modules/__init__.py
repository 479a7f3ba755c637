"""Networks (encoder, actor, twin Q) and the pixel SAC agent that wires them to the loss."""

from torchrl_pqda.modules.agent import (
    PixelSAC,
    SACConfig,
    load_agent,
    load_policy,
    save_agent_checkpoint,
)
from torchrl_pqda.modules.encoder import PixelEncoder
from torchrl_pqda.modules.heads import make_actor, make_qvalue

__all__ = [
    "PixelEncoder",
    "PixelSAC",
    "SACConfig",
    "load_agent",
    "load_policy",
    "make_actor",
    "make_qvalue",
    "save_agent_checkpoint",
]
