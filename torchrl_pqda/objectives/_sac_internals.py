"""The private parts of torchrl 0.14's ``SACLoss`` that :class:`~torchrl_pqda.objectives.PAQCLoss` relies on.

``SACLoss.forward`` is public and :class:`PAQCLoss` calls it; what it overrides is the public
``qvalue_v2_loss``, to put the clean and augmented rows through the twin Q heads in one batched call. That
method has no public building blocks, so the three it needs are reached here, each named after the torchrl
member it wraps, and tested against ``SACLoss.qvalue_v2_loss`` itself in ``tests/objectives/test_sac_internals.py`` (a
torchrl release that renames or changes one fails there, not in a training run):

- :func:`td_target`: ``SACLoss._compute_target_v2``, SAC v2's TD target (the next action drawn from the current
  policy, the min over the target Q heads minus ``alpha * log_prob``, discounted by the value estimator).
  PAQC's critic loss regresses to it, and SVEA regresses the augmented rows to the same target.
- :func:`twin_q`: ``SACLoss._vmap_qnetworkN0``, the Q network vmapped over its stacked head parameters.
- :func:`reduce`: ``LossModule._reduce_loss`` with ``LossModule._maybe_get_priority_weight``, the loss's
  ``reduction`` with priority weights and loss masks applied as ``SACLoss`` applies them.

One private hook is overridden rather than called: ``SACLoss._set_in_keys`` (``set_keys`` rebuilds the input
keys through it), so that ``tensor_keys.observation_aug`` stays in ``PAQCLoss.in_keys`` after ``set_keys``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase, TensorDictParams
from torchrl.objectives import SACLoss

__all__ = ["reduce", "td_target", "twin_q"]


def _member(loss: SACLoss, name: str):
    try:
        return getattr(loss, name)
    except AttributeError as err:
        import torchrl

        raise AttributeError(
            f"torchrl {torchrl.__version__}: SACLoss has no {name!r}, which PAQCLoss reaches through "
            f"torchrl_pqda/objectives/_sac_internals.py (written for torchrl 0.14); update that module."
        ) from err


def td_target(loss: SACLoss, tensordict: TensorDictBase) -> torch.Tensor:
    """SAC v2's TD target ``[*B]`` for the rows of ``tensordict`` (no gradient)."""
    return _member(loss, "_compute_target_v2")(tensordict)


def twin_q(loss: SACLoss, tensordict: TensorDictBase, params: TensorDictParams | None = None) -> torch.Tensor:
    """``Q_i(s, a)`` of every head, ``[num_qvalue_nets, *B]``, in one vmapped call (default: the online heads)."""
    params = loss.qvalue_network_params if params is None else params
    td = _member(loss, "_vmap_qnetworkN0")(tensordict.select(*loss.qvalue_network.in_keys, strict=False), params)
    return td.get(loss.tensor_keys.state_action_value).squeeze(-1)


def reduce(loss: SACLoss, value: torch.Tensor, tensordict: TensorDictBase) -> torch.Tensor:
    """``value`` (per sample) reduced by the loss's ``reduction``, with the batch's priority weights if any."""
    weights = _member(loss, "_maybe_get_priority_weight")(tensordict)
    return _member(loss, "_reduce_loss")(value, tensordict=tensordict, weights=weights)
