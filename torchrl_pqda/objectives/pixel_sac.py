"""TorchRL's ``SACLoss`` for actor and critic heads that read features of an encoder run outside the loss."""

from __future__ import annotations

from tensordict import TensorDictBase
from torch import Tensor
from torchrl.objectives import SACLoss


class PixelSACLoss(SACLoss):
    """``SACLoss`` whose actor loss sees detached features (the SAC-AE / DrQ gradient route).

    The encoder runs once per batch outside the loss and writes the feature key that the actor and the twin Q
    heads read (running it inside the Q network would run it once per Q copy). ``loss_qvalue`` then trains the
    Q heads *and* the encoder through the feature; ``loss_actor`` trains the actor only: the Q heads are
    already detached by ``SACLoss``, and the features are detached here, so the encoder gets no actor
    gradient. Everything else is TorchRL's SAC (v2, no value network).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl_pqda.modules.heads import make_actor, make_qvalue
        >>> spec = Bounded(-1, 1, shape=(2,))
        >>> loss = PixelSACLoss(make_actor(spec), make_qvalue(spec), loss_function="l2")
        >>> td = TensorDict(
        ...     feature=torch.randn(4, 50), action=spec.rand((4,)),
        ...     next=TensorDict(feature=torch.randn(4, 50), reward=torch.ones(4, 1),
        ...                     done=torch.zeros(4, 1, dtype=torch.bool),
        ...                     terminated=torch.zeros(4, 1, dtype=torch.bool), batch_size=[4]),
        ...     batch_size=[4])
        >>> sorted(k for k in loss(td).keys() if k.startswith("loss_"))
        ['loss_actor', 'loss_alpha', 'loss_qvalue']
    """

    def __init__(self, actor_network, qvalue_network, value_network=None, **kwargs) -> None:
        if value_network is not None:
            raise ValueError(
                f"{type(self).__name__} implements SAC v2 (twin Q, no state-value network); "
                f"got value_network={value_network!r}."
            )
        super().__init__(actor_network, qvalue_network, **kwargs)

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[Tensor, dict[str, Tensor]]:
        # Gradient route: the actor sees detached encoder features, so loss_actor never reaches the encoder.
        return super().actor_loss(tensordict.detach())
