"""Stop a diverging run loudly, naming the loss term or the action and the update.

Two checks, both cheap:

- :func:`check_update` after every update: each metric must be finite, and each ``loss_*`` term's magnitude
  at most ``max_abs_loss`` (the recipe's ``checks.max_abs_loss``, default ``1e8``). The bound sits far above
  what a sound run reaches: a Q-value is at most ``action_repeat / (1 - gamma)`` = 800 at action repeat 8 and
  reward 1, so the squared TD error of a sound critic stays below about ``1e6``.
- :class:`FiniteActions` on the collector's policy: an action that is not finite stops the run before it reaches
  the physics (dm_control would raise ``PhysicsError: mjWARN_BADCTRL``, which says nothing about why); and
  :func:`check_policy` before each checkpoint: an update can leave the losses finite and the weights so large
  that the next action overflows (learning rates of ``1e12``), which the loss check cannot see.

They raise :class:`DivergenceError` before a diverged agent is saved, so the last checkpoint on disk is the
last good one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["DivergenceError", "FiniteActions", "check_policy", "check_update"]

_ADVICE = ("The run stops here; its last checkpoint is the last good state (lower the learning rates, agent.*_lr, "
           "to go on).")


class DivergenceError(FloatingPointError):
    """A loss or an action that is not finite, or a loss past the divergence bound."""


def check_update(metrics: Mapping[str, float], update: int, max_abs_loss: float | None = 1e8) -> None:
    """Raise if an update's metrics show divergence.

    Args:
        metrics: the update's metrics (:meth:`~torchrl_pqda.agents.PixelSAC.update`'s dict of floats).
        update: the update's number, for the message.
        max_abs_loss: the largest ``|loss_*|`` accepted (``None``: no bound; non-finite values still raise).

    Raises:
        DivergenceError: naming the first offending term, its value and the update.

    Examples:
        >>> check_update({"loss_qvalue": 2.0, "alpha": 0.1}, update=3)
        >>> check_update({"loss_qvalue": float("nan")}, update=7)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        torchrl_pqda.runner.divergence.DivergenceError: update 7: loss_qvalue is nan. The run stops here; ...
    """
    for name, value in metrics.items():
        if not math.isfinite(value):
            raise DivergenceError(f"update {update}: {name} is {value}. {_ADVICE}")
        if max_abs_loss is not None and name.startswith("loss_") and abs(value) > max_abs_loss:
            raise DivergenceError(
                f"update {update}: |{name}| = {abs(value):.3g} exceeds checks.max_abs_loss={max_abs_loss:g} (the "
                f"run diverged). {_ADVICE} Raise checks.max_abs_loss, or set it to null, to allow larger losses."
            )


class FiniteActions(TensorDictModuleBase):
    """A policy whose actions are checked: a non-finite one raises :class:`DivergenceError`.

    Args:
        policy: the policy module (reads the observation, writes ``action_key``).
        updates: returns the number of updates done so far, for the message (e.g. ``lambda: int(agent.num_updates)``).
        action_key: the key the policy writes.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> bad = TensorDictModule(lambda x: x * float("inf") * 0, in_keys=["obs"], out_keys=["action"])
        >>> FiniteActions(bad, updates=lambda: 5)(TensorDict(obs=torch.ones(2, 1), batch_size=[2]))
        Traceback (most recent call last):
        ...
        torchrl_pqda.runner.divergence.DivergenceError: the policy returned a non-finite action (nan) after update 5: ...
    """

    def __init__(self, policy: TensorDictModuleBase, updates: Callable[[], int], action_key: NestedKey = "action"):
        super().__init__()
        self.policy = policy
        self.updates = updates
        self.action_key = action_key
        self.in_keys = list(policy.in_keys)
        self.out_keys = list(policy.out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict = self.policy(tensordict)
        action = tensordict.get(self.action_key)
        if not torch.isfinite(action).all():
            kind = "nan" if torch.isnan(action).any() else "inf"
            raise DivergenceError(
                f"the policy returned a non-finite action ({kind}) after update {self.updates()}: its weights or "
                f"activations overflowed, before the action reached the physics. {_ADVICE}"
            )
        return tensordict


@torch.no_grad()
def check_policy(policy: FiniteActions, observation: TensorDictBase) -> None:
    """Run ``policy`` (deterministic, no gradient, no RNG draw) on the last row of ``observation``: a non-finite
    action raises :class:`DivergenceError`. The recipe calls it before each checkpoint."""
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        policy(observation.reshape(-1)[-1:].select(*policy.in_keys, strict=False).clone())
