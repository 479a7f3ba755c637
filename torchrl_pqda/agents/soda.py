"""SODA (Hansen & Wang 2021) on the pixel SAC agent: its consistency loss composed as an auxiliary term.

``add_soda(agent)`` is what ``method.kind=soda`` runs on a freshly built :class:`~torchrl_pqda.agents.PixelSAC`
(the ``soda`` preset). Defaults are nicklashansen/dmcontrol-generalization-benchmark's ``src/arguments.py``
(``projection_dim`` 100, ``aux_lr`` 1e-3, ``aux_beta`` 0.9, ``aux_update_freq`` 2, ``soda_tau`` 0.005;
``soda_batch_size`` 256, twice ``batch_size`` 128, is the preset's buffer batch, ``2 * agent.batch_size``, with the
SAC loss on its first ``agent.batch_size`` rows: 256 and 128 at DMC-GB's batch; the ratio is kept at other
budgets, our choice).

As in the reference (``SODA.update``), SODA's objective is stepped apart, after the agent's SAC step
(``AuxiliaryLoss(separate=True)``): its own Adam (``aux_lr``, ``aux_beta``) over the projection, the predictor
*and the shared conv trunk* (the reference's ``soda_optimizer`` over ``predictor.parameters()``), then the
momentum update. ``separate=False`` makes it a term of the critic's objective instead (one backward; the trunk
then stepped by the critic's Adam on the summed gradient). Where it differs from the reference: SODA's rows are
one sample with the SAC batch as its first rows, rather than a second, independent sample.
"""

from __future__ import annotations

from torchrl_pqda.agents.auxiliary import AuxiliaryLoss
from torchrl_pqda.agents.pixel_sac import PixelSAC
from torchrl_pqda.keys import PIXELS, PIXELS_AUG
from torchrl_pqda.modules.encoder import ConvTrunk
from torchrl_pqda.objectives.soda import SODALoss

__all__ = ["add_soda"]


def add_soda(
    agent: PixelSAC,
    *,
    projection_dim: int = 100,
    lr: float = 1e-3,
    beta: float = 0.9,
    every: int = 2,
    tau: float = 0.005,
    separate: bool = True,
    clean_key=PIXELS,
    aug_key=PIXELS_AUG,
) -> SODALoss:
    """Compose SODA's loss into ``agent``: the term ``"soda"``, over the agent's own conv trunk.

    Args:
        agent: the agent (its encoder's convs are shared with SODA's projection encoder, not copied).
        projection_dim: SODA's embedding size (``projection_dim``).
        lr, beta: Adam learning rate and ``beta1`` of the projection and predictor (``aux_lr``, ``aux_beta``).
        every: run every ``every`` updates (``aux_update_freq``).
        tau: momentum of the target projection encoder, soft-updated after each SODA step (``soda_tau``).
        separate: step SODA's objective apart with its own Adam over its parameters, the shared trunk included
            (the reference); ``False``: a term of the critic's objective, its Adam over the heads only.
        clean_key, aug_key: the clean frames (the target branch) and the overlay-augmented ones (the online
            branch) in the sampled batch.

    Returns:
        the composed :class:`~torchrl_pqda.objectives.soda.SODALoss`.

    Examples:
        >>> import torch
        >>> from torchrl.data import Bounded
        >>> from torchrl_pqda.agents import SACConfig
        >>> agent = PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, SACConfig(hidden_dim=32))
        >>> soda = add_soda(agent)
        >>> sorted(agent.optimizers)
        ['actor_optim', 'alpha_optim', 'critic_optim', 'soda_optim']
    """
    trunk = ConvTrunk(agent.encoder.module)
    soda = SODALoss(trunk, trunk_dim=trunk.out_features, projection_dim=projection_dim)
    soda.set_keys(pixels=clean_key, pixels_aug=aug_key)
    agent.add_auxiliary("soda", AuxiliaryLoss(soda, lr=lr, betas=(beta, 0.999), every=every, tau=tau,
                                              separate=separate))
    return soda
