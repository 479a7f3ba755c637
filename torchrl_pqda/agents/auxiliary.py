"""Auxiliary objectives: extra loss terms (and their own modules) that ride on the agent's update, by composition.

A method that adds a term to pixel SAC (SODA's projection consistency, SGQN's attribution prediction, SMG's
reconstructions) is an :class:`AuxiliaryLoss` handed to :class:`~torchrl_pqda.agents.PixelSAC`, not a fork of
it (a TorchRL ``LossModule`` such as :class:`~torchrl_pqda.objectives.soda.SODALoss` is wrapped as it is:
``AuxiliaryLoss(SODALoss(...), every=2, tau=0.005)``): the agent encodes the batch, runs its SAC loss, runs each auxiliary on the same encoded batch, adds every
``loss_*`` entry they return to the critic's objective (one backward), steps each auxiliary's own parameters with
its own optimiser, then calls :meth:`AuxiliaryLoss.after_step` (for momentum targets). Its metrics are logged
with the others, its optimiser is saved and restored with the agent's.

A ``separate=True`` term is instead its own objective, as in references that give the auxiliary task an optimiser
of its own over the shared encoder too (SODA's ``soda_optimizer``, SGQN's and SMG's ``aux_optimizer``, each over
modules that hold the critic's encoder or its conv trunk): after the agent's step it runs on the same batch (its views written; it runs its own
forward passes), and its Adam steps *all* its trainable parameters, the shared encoder's included, with the
gradient norm optionally clipped.
"""

from __future__ import annotations

from collections.abc import Iterable

from tensordict import TensorDictBase
from torch import nn
from torchrl.objectives import LossModule, SoftUpdate

__all__ = ["AuxiliaryLoss"]


class AuxiliaryLoss(nn.Module):
    """Base class of the extra objectives :class:`~torchrl_pqda.agents.PixelSAC` composes.

    Wrap a loss module (``AuxiliaryLoss(loss)``), or subclass and implement :meth:`forward`. Either reads the
    batch *after* ``PixelSAC.encode`` (every view's features are there, with gradient to the encoder; the
    frames too) and returns a tensordict of ``loss_*`` entries (already weighted) and any diagnostics. The
    ``loss_*`` entries join the critic objective, so they train the encoder (stepped by the critic optimiser)
    and this module's own parameters; anything else returned is logged.

    Args:
        loss: a module ``batch -> loss_* entries`` to run as this term (``None``: the subclass's :meth:`forward`).
        lr: learning rate of this module's own Adam optimiser (over its parameters that the agent does not
            already optimise; none: no optimiser).
        betas: Adam's betas for that optimiser.
        every: run on every ``every``-th update only (1: every update).
        tau: with a ``LossModule`` that has target parameters, soft-update them by ``tau`` after each step where
            the term ran (TorchRL's ``SoftUpdate``; SODA: 0.005).
        separate: a separately optimised objective (see the module docstring) instead of a part of the critic's.
        max_grad_norm: with ``separate``, clip the gradient norm of its parameters to this before its step
            (``None``: no clipping).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> class FeatureNorm(AuxiliaryLoss):  # a toy term: keep the clean features small
        ...     def __init__(self):
        ...         super().__init__(lr=1e-3)
        ...         self.scale = torch.nn.Parameter(torch.ones(()))
        ...     def forward(self, batch):
        ...         return TensorDict(loss_norm=(self.scale * batch["feature"]).pow(2).mean())
        >>> term = FeatureNorm()
        >>> out = term(TensorDict(feature=torch.ones(2, 3), batch_size=[2]))
        >>> float(out["loss_norm"].detach()), len(list(term.own_parameters(shared=[])))
        (1.0, 1)
    """

    def __init__(
        self,
        loss: nn.Module | None = None,
        *,
        lr: float = 1e-3,
        betas: tuple[float, float] = (0.9, 0.999),
        every: int = 1,
        tau: float | None = None,
        separate: bool = False,
        max_grad_norm: float | None = None,
    ) -> None:
        super().__init__()
        name = type(self).__name__
        if not isinstance(every, int) or isinstance(every, bool) or every < 1:
            raise ValueError(f"{name}: every must be an int >= 1, got {every!r}")
        if lr <= 0:
            raise ValueError(f"{name}: lr must be > 0, got {lr!r}")
        if tau is not None and not isinstance(loss, LossModule):
            raise ValueError(f"{name}: tau soft-updates a LossModule's target parameters; got loss={loss!r}")
        if max_grad_norm is not None and (not separate or not max_grad_norm > 0):
            raise ValueError(f"{name}: max_grad_norm needs separate=True and a value > 0, got {max_grad_norm!r}")
        self.loss = loss
        self.separate = separate
        self.max_grad_norm = max_grad_norm
        self.lr = lr
        self.betas = tuple(betas)
        self.every = every
        self._target_updater = None if tau is None else SoftUpdate(loss, tau=tau)

    def forward(self, batch: TensorDictBase) -> TensorDictBase:
        if self.loss is None:
            raise NotImplementedError(f"{type(self).__name__}: give a loss module or implement forward(batch)")
        return self.loss(batch)

    def runs_at(self, update: int) -> bool:
        """Whether this term runs at the ``update``-th update (counted from 1)."""
        return update % self.every == 0

    def after_step(self) -> None:
        """Called after the optimisers stepped, on the updates where this term ran: soft-updates the wrapped
        loss's targets when ``tau`` was given (override for other momentum targets)."""
        if self._target_updater is not None:
            self._target_updater.step()

    def own_parameters(self, shared: Iterable[nn.Parameter]) -> list[nn.Parameter]:
        """The parameters its optimiser steps: its trainable ones not in ``shared`` (the agent's, stepped by its
        optimisers), or all of them for a ``separate`` term."""
        taken = set() if self.separate else {id(p) for p in shared}
        return [p for p in self.parameters() if p.requires_grad and id(p) not in taken]
