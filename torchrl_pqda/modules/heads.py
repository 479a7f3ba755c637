"""Actor and twin-Q heads that read encoder features (never pixels): the encoder runs outside them."""

from __future__ import annotations

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from tensordict.nn.common import NestedKey
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from torchrl_pqda.keys import ACTION, FEATURE


class TanhLogStd(nn.Module):
    """``[..., 2 * d] -> (loc, scale)`` with the log-std squashed by tanh into ``[low, high]`` (DMC-GB's actor).

    ``log_std = low + (high - low) * (tanh(x) + 1) / 2`` and ``scale = exp(log_std)``: DMControl-GB's
    ``Actor.forward`` with ``--actor_log_std_min -10 --actor_log_std_max 2``.

    Examples:
        >>> import torch
        >>> loc, scale = TanhLogStd(-10.0, 2.0)(torch.tensor([[0.5, -1e3], [0.5, 1e3]]))
        >>> scale.log().squeeze(-1).tolist()
        [-10.0, 2.0]
    """

    def __init__(self, low: float = -10.0, high: float = 2.0) -> None:
        super().__init__()
        if not low < high:
            raise ValueError(f"log-std bounds must satisfy low < high, got ({low}, {high}).")
        self.low, self.high = float(low), float(high)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, log_std = x.chunk(2, dim=-1)
        log_std = self.low + 0.5 * (self.high - self.low) * (torch.tanh(log_std) + 1)
        return loc, log_std.exp()


def make_actor(
    action_spec: TensorSpec,
    feature_dim: int = 50,
    hidden: int = 1024,
    feature_key: NestedKey = FEATURE,
    *,
    log_std_bounds: tuple[float, float] | None = None,
    projection_from: int | None = None,
) -> ProbabilisticActor:
    """Tanh-Normal actor over features: ``feature -> 1024 -> 1024 -> (loc, scale) -> TanhNormal``.

    Args:
        action_spec: the bounded action spec.
        feature_dim: size of the features the MLP reads.
        hidden: width of the MLP's two hidden layers.
        feature_key: the key the actor reads.
        log_std_bounds: ``(low, high)``: the log-std squashed by tanh into them (:class:`TanhLogStd`, DMC-GB's
            ``(-10, 2)``); ``None``: TorchRL's biased softplus scale (``NormalParamExtractor``).
        projection_from: read ``projection_from``-d inputs (the conv trunk's flattened output) through the
            actor's own ``Linear -> LayerNorm -> tanh`` projection to ``feature_dim`` (DMC-GB's actor encoder);
            ``None``: read ``feature_dim``-d features as they are.

    Examples:
        >>> from torchrl.data import Bounded
        >>> actor = make_actor(Bounded(-1, 1, shape=(2,)))
        >>> actor.in_keys
        ['feature']
    """
    action_dim = action_spec.shape[-1]
    params = (NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4) if log_std_bounds is None
              else TanhLogStd(*log_std_bounds))
    layers = [] if projection_from is None else [projection(projection_from, feature_dim)]
    net = nn.Sequential(
        *layers,
        MLP(in_features=feature_dim, out_features=2 * action_dim, num_cells=[hidden, hidden],
            activation_class=nn.ReLU),
        params,
    )
    module = TensorDictModule(net, in_keys=[feature_key], out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high},
        return_log_prob=False,
    )


def projection(in_features: int, feature_dim: int) -> nn.Sequential:
    """``Linear -> LayerNorm -> tanh``: the projection of conv features to ``feature_dim`` (SAC-AE, DMC-GB)."""
    return nn.Sequential(nn.Linear(in_features, feature_dim), nn.LayerNorm(feature_dim), nn.Tanh())


class _QNet(nn.Module):
    def __init__(self, feature_dim: int, action_dim: int, hidden: int) -> None:
        super().__init__()
        self.mlp = MLP(in_features=feature_dim + action_dim, out_features=1, num_cells=[hidden, hidden],
                       activation_class=nn.ReLU)

    def forward(self, feature: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([feature, action], dim=-1))


def make_qvalue(
    action_spec: TensorSpec,
    feature_dim: int = 50,
    hidden: int = 1024,
    feature_key: NestedKey = FEATURE,
) -> ValueOperator:
    """One Q head ``(feature, action) -> 1024 -> 1024 -> Q``; ``SACLoss`` makes the twin copies."""
    return ValueOperator(
        _QNet(feature_dim, action_spec.shape[-1], hidden),
        in_keys=[feature_key, ACTION],
        out_keys=["state_action_value"],
    )
