"""SGQN (Bertoin et al. 2022) on the pixel SAC agent: attribution mask, masked view and attribution prediction.

``add_sgqn(agent)`` is what ``method.kind=sgqn`` runs on a freshly built :class:`~torchrl_pqda.agents.PixelSAC`.
Per update (SuReLI/SGQN's ``SGSAC.update``):

1. **view** (:meth:`~torchrl_pqda.agents.PixelSAC.add_view`, before the encoder): the online critic's guided-
   backprop attribution of ``Q_1(s, a)`` to the frames, thresholded per sample and frame at ``quantile``
   (:class:`~torchrl_pqda.objectives.attribution.AttributionMask` -> ``attribution_mask``), then the masked
   frames (:class:`~torchrl_pqda.transforms.sgqn_view.SGQNMaskedView` -> ``pixels_masked``), which the agent's
   ``views`` map to ``feature_aug``;
2. **Q-consistency**: the agent's :class:`~torchrl_pqda.objectives.PAQCLoss` on that view. SGQN's own term is
   ``consistency="q_orig"``, ``detach_clean_q=False`` (the ``sgqn`` preset); ``consistency="paqc"`` is the
   paper's SGQN w/ PAQC (Table 5, ``sgqn_paqc``);
3. **attribution prediction** (every ``every`` updates, stepped apart after the agent's step, as the reference's
   ``update_aux``: ``AuxiliaryLoss(separate=True)``): the decoder on the critic's encoder predicts, from the
   overlay-augmented frames (``pixels_overlay``, written at sampling), the attribution mask recomputed with the
   critic as it is after its step; its Adam steps the decoder *and the shared encoder* (the reference's
   ``aux_optimizer`` over ``attribution_predictor.parameters()``).

``mask="buffer"`` replaces the attribution mask by the GMM mask cached in the buffer (``"mask"``) in both the
view and the prediction target: the paper's SGQN w/ GMM-Mask (Tables 5, 6, ``sgqn_gmm``); no attribution is
computed then.

Defaults are SuReLI/SGQN's ``DMC/src/arguments.py`` and ``DMC/scripts/sgsac.sh``: ``sgqn_quantile`` 0.98 (the
script's, for cartpole; DinoMini00/SMG's ``scripts/sgsac.sh`` uses 0.98 for walker; argparse default 0.9),
``aux_lr`` 3e-4, ``aux_beta`` 0.9, ``aux_update_freq`` 2. ``separate=False`` makes the prediction a term of the
critic's objective instead (one backward, its target the mask of the update's view, the decoder alone on the
auxiliary Adam): cheaper, not the reference.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import torch
from tensordict import TensorDictBase
from tensordict.nn.common import NestedKey
from torch import nn

from torchrl_pqda.agents.auxiliary import AuxiliaryLoss
from torchrl_pqda.agents.pixel_sac import PixelSAC
from torchrl_pqda.keys import ACTION, ATTRIBUTION_MASK, MASK, PIXELS, PIXELS_MASKED, PIXELS_OVERLAY
from torchrl_pqda.modules.attribution_predictor import AttributionDecoder
from torchrl_pqda.objectives.attribution import AttributionMask
from torchrl_pqda.objectives.sgqn import SGQNAttributionLoss
from torchrl_pqda.transforms.sgqn_view import SGQNMaskedView

__all__ = ["PostStepTarget", "add_sgqn", "critic_q"]


def critic_q(agent: PixelSAC, head: int = 0) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    """``q(pixels, action) -> Q_head [*B, 1]``: the agent's online encoder and its ``head``-th Q head, as they are now.

    Examples:
        >>> import torch
        >>> from torchrl.data import Bounded
        >>> from torchrl_pqda.agents import SACConfig
        >>> agent = PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, SACConfig(hidden_dim=32))
        >>> critic_q(agent)(torch.zeros(2, 9, 84, 84, dtype=torch.uint8), torch.zeros(2, 1)).shape
        torch.Size([2, 1])
    """
    loss = agent.loss
    if not 0 <= head < loss.num_qvalue_nets:
        raise ValueError(f"critic_q: head must be in [0, {loss.num_qvalue_nets}), got {head}")

    def q(pixels: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        feature = agent.encoder.module(pixels)
        with loss.qvalue_network_params[head].to_module(loss.qvalue_network):
            return loss.qvalue_network.module(feature, action)

    return q


class PostStepTarget(nn.Module):
    """Recompute the prediction target with the critic as it is now, then the prediction loss (SGQN's
    ``update_aux`` runs after the critic's step, on a mask computed after it). The batch's own mask is left as
    it was."""

    def __init__(self, mask: AttributionMask, prediction: SGQNAttributionLoss) -> None:
        super().__init__()
        self.mask, self.prediction = mask, prediction

    def forward(self, batch: TensorDictBase) -> TensorDictBase:
        return self.prediction(self.mask(batch.clone(False)))


def add_sgqn(
    agent: PixelSAC,
    *,
    quantile: float = 0.98,
    mask: Literal["attribution", "buffer"] = "attribution",
    lr: float = 3e-4,
    beta: float = 0.9,
    every: int = 2,
    separate: bool = True,
    seed: int | None = None,
    view_key: NestedKey = PIXELS_MASKED,
    overlay_key: NestedKey = PIXELS_OVERLAY,
) -> SGQNAttributionLoss:
    """Compose SGQN into ``agent``: the views ``"attribution"`` (unless ``mask="buffer"``) and ``"sgqn_masked"``,
    and the auxiliary term ``"sgqn"``.

    Args:
        agent: the agent; for a Q-consistency term its ``views`` must map ``view_key`` to its augmented feature.
        quantile: SGQN's ``sgqn_quantile``: about ``1 - quantile`` of each frame's pixels are salient.
        mask: ``"attribution"`` (SGQN) or ``"buffer"`` (the GMM mask the buffer stores, ``"mask"``).
        lr, beta: Adam learning rate and ``beta1`` of the decoder (``aux_lr``, ``aux_beta``).
        every: the attribution prediction runs every ``every`` updates (``aux_update_freq``).
        separate: step the prediction apart after the agent's step, on a recomputed mask, with its own Adam over
            the decoder and the shared encoder (the reference); ``False``: a term of the critic's objective.
        seed: seed of the masked view's generator (its fill value).
        view_key: where the masked frames go.
        overlay_key: the overlay-augmented frames the attribution predictor reads.

    Returns:
        the composed :class:`~torchrl_pqda.objectives.sgqn.SGQNAttributionLoss`.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from torchrl_pqda.agents import SACConfig
        >>> views = {"pixels": "feature", "pixels_masked": "feature_aug"}
        >>> config = SACConfig(hidden_dim=32, consistency="q_orig", detach_clean_q=False, views=views)
        >>> agent = PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, config)
        >>> _ = add_sgqn(agent)
        >>> list(agent.update_views), sorted(agent.optimizers)[-1]
        (['attribution', 'sgqn_masked'], 'sgqn_optim')
    """
    if mask not in ("attribution", "buffer"):
        raise ValueError(f"add_sgqn: mask must be 'attribution' or 'buffer', got {mask!r}")
    if agent.config.consistency != "none" and view_key not in agent.views:
        raise ValueError(
            f"add_sgqn: the agent's consistency term ({agent.config.consistency!r}) reads the masked view, but "
            f"its views {agent.views} do not encode {view_key!r}; map it to the augmented feature key"
        )
    mask_key = ATTRIBUTION_MASK if mask == "attribution" else MASK
    attribution = None
    if mask == "attribution":
        modules = [agent.encoder.module, agent.loss.qvalue_network]  # their nn.ReLUs are guided
        attribution = AttributionMask(critic_q(agent), quantile, in_keys=[PIXELS, ACTION], out_keys=[mask_key],
                                      modules=modules)
        agent.add_view("attribution", attribution)
    if view_key in agent.views:
        agent.add_view("sgqn_masked", SGQNMaskedView(in_keys=[PIXELS, mask_key], out_keys=[view_key], seed=seed))
    encoder = agent.encoder.module
    decoder = AttributionDecoder(encoder.feature_dim, agent.action_spec.shape[-1], encoder.in_channels,
                                 encoder.image_size)
    prediction = SGQNAttributionLoss(encoder, decoder)
    prediction.set_keys(pixels_aug=overlay_key, mask=mask_key)
    term = PostStepTarget(attribution, prediction) if separate and attribution is not None else prediction
    agent.add_auxiliary("sgqn", AuxiliaryLoss(term, lr=lr, betas=(beta, 0.999), every=every, separate=separate))
    return prediction
