"""DMControl-GB's weight initialisation (its ``algorithms/modules.py``, ``weight_init``; SAC-AE's before it).

Linear layers get orthogonal weights; 3x3 convolutions get a delta-orthogonal kernel (Xiao et al. 2018): zeros
except an orthogonal matrix, with ReLU gain, at the kernel's centre. Biases are zero. LayerNorm keeps its
(1, 0) affine.
"""

from __future__ import annotations

from torch import nn


def dmcgb_init_(module: nn.Module) -> nn.Module:
    """Initialise every ``Linear`` and ``Conv2d`` inside ``module`` in place, as DMControl-GB does; returns it.

    Examples:
        >>> import torch
        >>> conv = dmcgb_init_(nn.Conv2d(9, 32, 3))
        >>> bool(conv.weight[:, :, 0, 0].abs().sum() == 0), conv.weight[:, :, 1, 1].shape
        (True, torch.Size([32, 9]))
    """
    for m in module.modules():
        if isinstance(m, nn.Linear):
            nn.init.orthogonal_(m.weight)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.Conv2d):
            h, w = m.kernel_size
            if h != w or h % 2 == 0:
                raise ValueError(f"delta-orthogonal init needs a square odd kernel, got {m.kernel_size}.")
            nn.init.zeros_(m.weight)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
            nn.init.orthogonal_(m.weight.data[:, :, h // 2, w // 2], nn.init.calculate_gain("relu"))
    return module
