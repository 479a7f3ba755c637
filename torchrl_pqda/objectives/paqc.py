"""Policy-aligned Q-consistency (PAQC, eq. 5) on top of TorchRL's ``SACLoss``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDictBase
from tensordict.nn.common import NestedKey
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives.utils import distance_loss

from torchrl_pqda.keys import FEATURE, FEATURE_AUG
from torchrl_pqda.objectives import _sac_internals as sac
from torchrl_pqda.objectives.pixel_sac import PixelSACLoss

Consistency = Literal["paqc", "q_orig", "svea", "none"]


class PAQCLoss(PixelSACLoss):
    r"""SAC with a Q-consistency term between clean and augmented observations.

    ``L_critic = L_Q + lambda * L_cons`` (the paper's critic objective) where, per ``consistency``:

    - ``"paqc"`` (eq. 5): ``L_PAQC = E[(Q(s, a) - Q(Aug(s), a'))^2]`` with ``a' = mu(Aug(s))`` the
      deterministic mean of the *current* policy on the augmented observation;
    - ``"q_orig"`` (eq. 4): the same with the buffer action ``a`` on both sides (SGQN/SMG style);
    - ``"svea"``: SVEA's augmented critic loss, ``E[(Q(Aug(s), a) - y)^2]`` with ``y`` the TD target
      (Hansen et al. 2021), written as ``loss_svea``;
    - ``"none"``: plain pixel SAC (the output has no consistency term).

    The augmented observation is read from ``tensor_keys.observation_aug`` and substituted for
    ``tensor_keys.observation`` (the key the actor and Q networks read: encoder features by default, or
    pixels if the encoder lives inside the networks). ``Q(s, a)`` is the one the critic loss computes: the
    clean and augmented rows go through the twin Q heads in one batched call, so no Q (or encoder) pass is
    repeated. That call is this class's :meth:`qvalue_v2_loss`, which ``SACLoss.forward`` runs; everything
    else (the TD target, the actor and temperature losses, priorities, ``reduction``) is ``SACLoss``'s own.

    Choices the paper leaves open, with our defaults:

    - ``detach_clean_q=True``: ``Q(s, a)`` is the target side of the consistency term (no gradient), so
      ``L_PAQC`` pulls the augmented Q towards the clean one and not the reverse. With ``False`` both sides
      get gradient.
    - ``detach_policy_action=True``: ``a'`` carries no gradient to the actor (``L_PAQC`` is a critic loss).
      With ``False``, ``L_PAQC`` also reaches the actor parameters through ``a'``. In both cases the actor
      reads detached features, so this path never reaches the encoder.
    - ``reduce_heads="mean"``: the squared gap is averaged over the Q heads ("mean over both Q heads");
      ``"sum"`` sums it over the heads, as ``L_Q`` and SVEA's term are (so ``lmbda`` weighs each head as
      ``L_Q`` does; ``"mean"`` halves it with two heads); ``"min"`` compares ``min_i Q_i`` on both sides.
    - ``clean_action="buffer"``: the clean side is ``Q(s, a)`` with the buffer action, eq. 5 as written. That
      leaves a gap ``Q(s, a) - Q(s, mu(s))`` even for an encoder that ignores the augmentation; Theorem 1's bound
      assumes ``a = mu(s)``, which ``"policy"`` uses: ``(Q(s, mu(s)) - Q(Aug(s), mu(Aug(s))))^2``.

    Args:
        actor_network, qvalue_network: as for :class:`~torchrl.objectives.SACLoss` (actor and Q heads reading
            ``tensor_keys.observation``).
        consistency: which consistency term (see above).
        lmbda: the weight ``lambda``; the term (``loss_paqc``, ``loss_q_orig`` or ``loss_svea``, named for its
            consistency) is returned already multiplied by it,
            so that the sum of the ``loss_*`` entries is the full objective.
        detach_clean_q, detach_policy_action, reduce_heads, clean_action: see above.
        **kwargs: forwarded to ``SACLoss`` (``loss_function``, ``alpha_init``, ``num_qvalue_nets``,
            ``reduction``, ``scalar_output_mode``, ...).

    The output holds ``loss_actor``, ``loss_qvalue``, ``loss_alpha``, the consistency term ``loss_<consistency>``
    (``loss_paqc``, ``loss_q_orig``, ``loss_svea``), and the
    diagnostics ``alpha``, ``entropy``, ``q_mean`` (mean clean Q), ``q_aug_mean`` and ``q_gap`` (mean
    ``|Q(s, a) - Q(Aug(s), a*)|`` over heads and batch); with ``"paqc"`` also ``q_gap_view``
    (``|Q(s, mu(s)) - Q(Aug(s), mu(Aug(s)))|``: what the augmentation alone moves) and ``q_gap_action``
    (``|Q(s, a) - Q(s, mu(s))|``: the buffer action's part), whatever ``clean_action``. With ``reduction="none"`` the ``loss_*`` entries are
    per sample (the output's batch size is the input's) and the scalar diagnostics follow ``SACLoss``'s
    ``scalar_output_mode`` (``"exclude"``: left out; ``"non_tensor"``: kept as non-tensor entries).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl_pqda.modules.heads import make_actor, make_qvalue
        >>> spec = Bounded(-1, 1, shape=(2,))
        >>> loss = PAQCLoss(make_actor(spec), make_qvalue(spec), lmbda=0.5, loss_function="l2")
        >>> nxt = TensorDict(feature=torch.randn(4, 50), reward=torch.ones(4, 1),
        ...                  done=torch.zeros(4, 1, dtype=torch.bool),
        ...                  terminated=torch.zeros(4, 1, dtype=torch.bool), batch_size=[4])
        >>> td = TensorDict(feature=torch.randn(4, 50), feature_aug=torch.randn(4, 50),
        ...                 action=spec.rand((4,)), next=nxt, batch_size=[4])
        >>> out = loss(td)
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_actor', 'loss_alpha', 'loss_paqc', 'loss_qvalue']
        >>> per_sample = PAQCLoss(make_actor(spec), make_qvalue(spec), reduction="none", scalar_output_mode="exclude")
        >>> per_sample(td.clone())["loss_paqc"].shape
        torch.Size([4])
    """

    @dataclass
    class _AcceptedKeys(PixelSACLoss._AcceptedKeys):
        """Keys of :class:`~torchrl.objectives.SACLoss` plus the two views.

        Attributes:
            observation (NestedKey): what the actor and Q networks read for the clean view. Defaults to
                ``"feature"``.
            observation_aug (NestedKey): the same for the augmented view. Defaults to ``"feature_aug"``.
            actor_observation (NestedKey): what the actor reads for the clean view, when it is not what the Q
                networks read (an actor with its own projection of the conv trunk, DMControl-GB's). Defaults to
                ``None``: ``observation``.
            actor_observation_aug (NestedKey): the same for the augmented view. Defaults to ``None``:
                ``observation_aug``.
        """

        observation: NestedKey = FEATURE
        observation_aug: NestedKey = FEATURE_AUG
        actor_observation: NestedKey | None = None
        actor_observation_aug: NestedKey | None = None

    default_keys = _AcceptedKeys

    def __init__(
        self,
        actor_network,
        qvalue_network,
        *,
        consistency: Consistency = "paqc",
        lmbda: float = 1.0,
        detach_clean_q: bool = True,
        detach_policy_action: bool = True,
        reduce_heads: Literal["mean", "sum", "min"] = "mean",
        clean_action: Literal["buffer", "policy"] = "buffer",
        **kwargs,
    ) -> None:
        if consistency not in ("paqc", "q_orig", "svea", "none"):
            raise ValueError(
                f"consistency must be one of 'paqc', 'q_orig', 'svea', 'none'; got {consistency!r}."
            )
        if reduce_heads not in ("mean", "sum", "min"):
            raise ValueError(f"reduce_heads must be 'mean', 'sum' or 'min', got {reduce_heads!r}.")
        if clean_action not in ("buffer", "policy"):
            raise ValueError(f"clean_action must be 'buffer' or 'policy', got {clean_action!r}.")
        if clean_action == "policy" and consistency != "paqc":
            raise ValueError(f"clean_action='policy' is a choice of consistency='paqc' (eq. 5), got {consistency!r}.")
        if lmbda < 0:
            raise ValueError(f"lmbda must be >= 0, got {lmbda}.")
        # set before SACLoss.__init__, whose set_keys call reads them through _set_in_keys
        self.consistency = consistency
        self.lmbda = lmbda
        self.detach_clean_q = detach_clean_q
        self.detach_policy_action = detach_policy_action
        self.reduce_heads = reduce_heads
        self.clean_action = clean_action
        super().__init__(actor_network, qvalue_network, **kwargs)
        extra = [] if consistency == "none" else [f"loss_{consistency}"]  # each term logs under its own name
        diagnostics = ["q_mean"] + ([] if consistency == "none" else ["q_aug_mean", "q_gap"])
        if consistency == "paqc":
            diagnostics += ["q_gap_view", "q_gap_action"]
        self.out_keys = [*self.out_keys, *extra, *diagnostics]
        self._shared_pass: dict[str, torch.Tensor] | None = None

    def actor_key(self, augmented: bool = False) -> NestedKey:
        """The key the actor reads for the clean (or augmented) view."""
        keys = self.tensor_keys
        own = keys.actor_observation_aug if augmented else keys.actor_observation
        return own if own is not None else (keys.observation_aug if augmented else keys.observation)

    def _set_in_keys(self):
        super()._set_in_keys()
        if self.consistency != "none":
            extra = {self.tensor_keys.observation_aug}
            if self.consistency == "paqc":
                extra.add(self.actor_key(augmented=True))
            self.in_keys = sorted({*self.in_keys, *extra}, key=str)

    def _check_keys(self, tensordict: TensorDictBase) -> None:
        for name, net, key in (("qvalue", self.qvalue_network, self.tensor_keys.observation),
                               ("actor", self.actor_network, self.actor_key())):
            if key not in net.in_keys:
                raise KeyError(
                    f"{key!r} is not read by the {name} network (in_keys {net.in_keys}); set_keys(observation=...) "
                    "to the key the Q network reads (and actor_observation=... to the actor's, if it differs)."
                )
        views = {"paqc": [self.tensor_keys.observation_aug, self.actor_key(augmented=True)],
                 "none": []}.get(self.consistency, [self.tensor_keys.observation_aug])
        for aug in views:
            if aug not in tensordict.keys(True):
                raise KeyError(
                    f"consistency={self.consistency!r} reads the augmented view {aug!r}, which the batch lacks "
                    f"(keys {sorted(map(str, tensordict.keys(True, True)))}); set_keys(observation_aug=...)."
                )

    def policy_mean(self, tensordict: TensorDictBase, observation: NestedKey) -> torch.Tensor:
        """``mu(obs)``: the deterministic action of the current policy on the (detached) actor input at
        ``observation``."""
        td = tensordict.select(*self.actor_network.in_keys, strict=False).detach()
        td.set(self.actor_key(), tensordict.get(observation).detach())
        params = self.actor_network_params.detach() if self.detach_policy_action else self.actor_network_params
        with set_exploration_type(ExplorationType.DETERMINISTIC), params.to_module(self.actor_network):
            return self.actor_network.get_dist(td).deterministic_sample

    def _q_values(self, tensordict: TensorDictBase) -> list[torch.Tensor]:
        """Twin-Q values ``[num_q, B]``: ``Q(s, a)``; unless ``"none"``, the augmented rows; with ``"paqc"``,
        ``Q(s, mu(s))`` last (the policy-aligned clean side, and the view and action gaps' reference)."""
        td_q = tensordict.select(*self.qvalue_network.in_keys, strict=False)
        if self.consistency == "none":
            return [sac.twin_q(self, td_q)]
        td_aug = td_q.clone(False)
        td_aug.set(self.tensor_keys.observation, tensordict.get(self.tensor_keys.observation_aug))
        rows, q_pol = [td_q, td_aug], None
        if self.consistency == "paqc":  # eq. 5: a' = mu(Aug(s)); q_orig (eq. 4) keeps the buffer action
            td_aug.set(self.tensor_keys.action, self.policy_mean(tensordict, self.actor_key(augmented=True)))
            td_pol = td_q.clone(False)
            td_pol.set(self.tensor_keys.action, self.policy_mean(tensordict, self.actor_key()))
            if self.clean_action == "policy":  # a term of the loss: in the batched call, with its gradient
                rows.append(td_pol)
            else:  # a diagnostic only (the view and action gaps): apart, without gradient
                with torch.no_grad():
                    q_pol = sac.twin_q(self, td_pol)
        q = sac.twin_q(self, torch.cat(rows, 0))  # one call: clean and augmented rows together
        return list(q.chunk(len(rows), dim=1)) + ([q_pol] if q_pol is not None else [])

    def qvalue_v2_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """``L_Q`` (TorchRL's SAC v2 critic loss, summed over the Q heads) and, from the same Q pass, the
        consistency term (``loss_<consistency>``) and the Q diagnostics, returned in the metadata."""
        target = sac.td_target(self, tensordict)
        q, *views = self._q_values(tensordict)
        loss_qvalue = distance_loss(q, target.expand_as(q), loss_function=self.loss_function).sum(0)
        metadata = {"td_error": (q - target).abs().detach().max(0)[0], "q_mean": q.detach().mean()}
        if views:
            metadata.update(self._consistency_terms(q, *views, target=target, tensordict=tensordict))
        if self._shared_pass is not None:  # inside forward: hand the terms over (SACLoss keeps td_error only)
            self._shared_pass.update(metadata)
        return sac.reduce(self, loss_qvalue, tensordict), metadata

    def _consistency_terms(self, q, q_aug, q_pol=None, *, target, tensordict) -> dict[str, torch.Tensor]:
        terms = {"q_aug_mean": q_aug.detach().mean(), "q_gap": (q - q_aug).detach().abs().mean()}
        if q_pol is not None:
            terms["q_gap_view"] = (q_pol - q_aug).detach().abs().mean()
            terms["q_gap_action"] = (q - q_pol).detach().abs().mean()
        if self.consistency == "svea":
            # SVEA: the augmented view regresses to the same TD target as the clean one.
            loss = distance_loss(q_aug, target.expand_as(q_aug), loss_function=self.loss_function).sum(0)
            terms["loss_svea"] = self.lmbda * sac.reduce(self, loss, tensordict)
            return terms
        q_ref = q_pol if self.clean_action == "policy" else q
        q_ref = q_ref.detach() if self.detach_clean_q else q_ref
        if self.reduce_heads == "min":
            gap = (q_ref.min(0)[0] - q_aug.min(0)[0]).pow(2)
        elif self.reduce_heads == "sum":  # as L_Q and SVEA's term: each head weighs lambda
            gap = (q_ref - q_aug).pow(2).sum(0)
        else:  # eq. 5 (and eq. 4 for q_orig): the squared gap averaged over both Q heads
            gap = (q_ref - q_aug).pow(2).mean(0)
        terms[f"loss_{self.consistency}"] = self.lmbda * sac.reduce(self, gap, tensordict)
        return terms

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """``SACLoss.forward`` (whose critic loss is :meth:`qvalue_v2_loss`) plus the consistency term."""
        self._check_keys(tensordict)
        self._shared_pass = shared = {}
        try:
            out = super().forward(tensordict)
        finally:
            self._shared_pass = None
        for key in self.out_keys:
            if key not in shared:
                continue
            value = shared[key]
            if key.startswith("loss_") or self.reduction != "none":
                out.set(key, value)
            elif self.scalar_output_mode == "non_tensor":
                out.set_non_tensor(key, value)
        return out
