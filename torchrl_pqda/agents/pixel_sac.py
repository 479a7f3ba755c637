"""The pixel SAC agent: encoder, heads, loss, optimisers and the update step, wired once for the recipe.

One update (DMControl-GB's SAC schedule), :meth:`PixelSAC.update`:

1. the encoder runs **once per view** (clean, augmented), with gradient, and the target encoder runs once on
   the next frames without gradient (:meth:`PixelSAC.encode`);
2. the loss (:class:`~torchrl_pqda.objectives.PAQCLoss`, a ``SACLoss``) reads those features, and so does every
   :class:`~torchrl_pqda.agents.AuxiliaryLoss` the agent was given (:meth:`PixelSAC.losses`);
3. the critic optimiser steps the Q heads *and* the encoder every update; the actor and temperature step
   every ``actor_update_freq`` updates (after the critic's step with ``config.critic_first``, DMC-GB's order); the
   target Q heads (tau 0.01) and target encoder (tau 0.05) are soft-updated every ``target_update_freq``
   updates (:meth:`PixelSAC.step`).

``SACConfig`` follows DMControl-GB's SAC (``src/algorithms/``) where that costs nothing; its three costly details
are options (``budget=paper`` sets them). ``LEGACY_CONFIG`` holds the values before (SAC-AE/DrQ's).

Extension points, so that a method built on this agent composes rather than forks it:

- ``config.views``: which frame keys the encoder reads and which feature keys it writes (a new view is a key);
- :meth:`PixelSAC.add_view`: a module that writes a view *in the update*, from the agent's current networks,
  before the encoder runs (SGQN's attribution-masked frames);
- ``auxiliaries``: extra loss terms with their own modules and optimisers (:class:`AuxiliaryLoss`), joining the
  critic's objective, or (``separate=True``) stepped as an objective of their own after the agent's step;
- ``config.batch_size``: the rows of each sampled batch the SAC loss trains on, when an auxiliary term wants a
  larger batch than SAC (SODA's 256 against SAC's 128);
- the loss's ``loss_*`` outputs: every entry but ``loss_actor`` and ``loss_alpha`` joins the critic objective,
  so a ``PAQCLoss`` subclass that returns a new term is trained without touching the agent;
- :meth:`PixelSAC.losses` computes, :meth:`PixelSAC.step` applies; :attr:`PixelSAC.optimizers` lists every
  optimiser (the checkpoint saves them all by name).

Precision (``config.precision``) is the encoder's: with ``bf16`` its convs compute in bf16 in the update, the
collection policy and evaluation; the rest stays fp32 (:mod:`torchrl_pqda.precision` says why).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from tensordict.nn.common import NestedKey
from torch import nn
from torchrl.data import TensorSpec
from torchrl.objectives import SoftUpdate

from torchrl_pqda.agents.auxiliary import AuxiliaryLoss
from torchrl_pqda.keys import ACTOR_INPUT, PIXELS, VIEWS
from torchrl_pqda.modules.encoder import PixelEncoder
from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.modules.weight_init import dmcgb_init_
from torchrl_pqda.objectives.paqc import Consistency, PAQCLoss
from torchrl_pqda.precision import Precision

__all__ = ["LEGACY_CONFIG", "PixelSAC", "SACConfig", "actor_input"]


def actor_input(feature_key: NestedKey) -> tuple:
    """The key of what the actor reads for the view whose critic features are at ``feature_key``."""
    return (ACTOR_INPUT, *(feature_key if isinstance(feature_key, tuple) else (feature_key,)))


class _ConvFeatures(nn.Module):
    """The encoder's conv features of the pixels: the policy's first module for an actor with its own projection.
    The encoder is a submodule, so the policy holds it (its weights, its precision); its head goes unused."""

    def __init__(self, encoder: PixelEncoder) -> None:
        super().__init__()
        self.encoder = encoder

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.encoder.conv_features(pixels)


#: the loss entries that train the actor and the temperature; every other ``loss_*`` entry trains the critic
ACTOR_TERMS = ("loss_actor", "loss_alpha")


@dataclass
class SACConfig:
    """Agent hyper-parameters; defaults are DMControl-GB's SAC (Hansen et al.) except where noted."""

    encoder_layers: int = 4  # conv layers: 4 as in SAC-AE/DrQ; 11 in DMControl-GB
    num_filters: int = 32  # filters per conv layer
    feature_dim: int = 50  # encoder output (SAC-AE/DrQ: 50; DMControl-GB: 100)
    hidden_dim: int = 1024  # actor and critic head width (two layers)
    actor_lr: float = 1e-3  # Adam, beta1 0.9
    critic_lr: float = 1e-3  # Adam, beta1 0.9; also steps the encoder
    alpha_lr: float = 1e-4  # Adam, beta1 0.5
    init_temperature: float = 0.1
    gamma: float = 0.99  # discount
    critic_tau: float = 0.01  # target Q soft update
    encoder_tau: float = 0.05  # target encoder soft update
    actor_update_freq: int = 2  # actor and alpha step every N updates
    target_update_freq: int = 2  # targets soft-update every N updates
    consistency: Consistency = "none"  # "none" (SAC), "paqc" (eq. 5), "q_orig" (eq. 4), "svea"
    lmbda: float = 1.0  # weight of the consistency term in the critic loss
    detach_clean_q: bool = True  # Q(s, a) is the target side of L_PAQC
    detach_policy_action: bool = True  # a' = mu(Aug(s)) carries no gradient to the actor
    reduce_heads: Literal["mean", "sum", "min"] = "mean"  # L_PAQC over the Q heads
    clean_action: Literal["buffer", "policy"] = "buffer"  # L_PAQC's clean side: Q(s, a) (eq. 5) or Q(s, mu(s))
    views: dict = field(default_factory=lambda: dict(VIEWS))  # frame key -> feature key, clean view first
    precision: Precision = "fp32"  # encoder convs: fp32 | bf16 | auto (bf16 where the device computes it natively)
    channels_last: bool = False  # NHWC conv layout (faster on CPU: results/bench/update_speed.md)
    compile: bool = False  # torch.compile the encoder and its target (slow first update; no gain measured on CPU)
    batch_size: int | None = None  # rows of each batch the SAC loss uses (None: all); auxiliaries see every row
    # DMControl-GB's SAC details (src/algorithms/modules.py); the other value of each is the SAC-AE/DrQ one
    init: Literal["dmcgb", "torch"] = "dmcgb"  # dmcgb: orthogonal Linear, delta-orthogonal conv, zero bias
    log_std_bounds: tuple[float, float] | None = (-10.0, 2.0)  # tanh-squashed log-std; None: softplus scale
    pixel_offset: float = 0.0  # encoder input: pixels / 255 + offset (DMC-GB 0; DrQ -0.5)
    last_conv_relu: bool = False  # a ReLU after the last conv (DrQ / SAC-AE); DMC-GB's trunk ends with the conv
    # DMControl-GB's values of these three cost update time (results/bench/sac_details.md): budget=paper sets them
    critic_first: bool = False  # True (DMC-GB): the actor loss is computed after the critic's step
    actor_projection: Literal["shared", "own"] = "shared"  # own (DMC-GB): the actor's projection of the conv trunk
    next_action: Literal["target", "online"] = "target"  # online (DMC-GB): the TD target's action, online encoder


#: what checkpoints saved before these fields existed were trained with (DMC-GB's settings became the defaults later)
LEGACY_CONFIG = {"init": "torch", "log_std_bounds": None, "pixel_offset": -0.5, "last_conv_relu": True,
                 "critic_first": False, "actor_projection": "shared", "next_action": "target"}


def _merge(out: TensorDictBase, terms: TensorDictBase, name: str) -> None:
    clash = set(terms.keys()) & set(out.keys())
    if clash:
        raise KeyError(f"auxiliary {name!r} returns {sorted(clash)}, which another term already wrote")
    out.update(terms)


class PixelSAC(nn.Module):
    """Pixel SAC (optionally with a Q-consistency term) on TorchRL's ``SACLoss``.

    Args:
        action_spec: the env's bounded action spec.
        in_channels: channels of the stacked frames (``3 * frame_stack``).
        image_size: frame height and width.
        config: hyper-parameters (:class:`SACConfig`).
        auxiliaries: extra loss terms by name (:class:`~torchrl_pqda.agents.AuxiliaryLoss`), run on every
            encoded batch (or every ``term.every`` updates), each with its own optimiser ``"<name>_optim"``.

    Examples:
        >>> import torch
        >>> from torchrl.data import Bounded
        >>> agent = PixelSAC(Bounded(-1, 1, shape=(1,)), in_channels=9, image_size=84)
        >>> from tensordict import TensorDict
        >>> td = TensorDict(pixels=torch.zeros(2, 9, 84, 84, dtype=torch.uint8), batch_size=[2])
        >>> agent.policy(td)["action"].shape
        torch.Size([2, 1])
        >>> sorted(agent.optimizers)
        ['actor_optim', 'alpha_optim', 'critic_optim']
    """

    def __init__(
        self,
        action_spec: TensorSpec,
        in_channels: int = 9,
        image_size: int = 84,
        config: SACConfig | None = None,
        *,
        auxiliaries: Mapping[str, AuxiliaryLoss] | None = None,
    ) -> None:
        super().__init__()
        self.config = config = config or SACConfig()
        self.action_spec = action_spec
        if PIXELS not in config.views:
            raise ValueError(f"config.views must map the clean {PIXELS!r} key to a feature key, got {config.views}.")
        self.views: dict[NestedKey, NestedKey] = dict(config.views)
        clean_feature = self.views[PIXELS]
        for name, allowed in (("init", ("dmcgb", "torch")), ("actor_projection", ("own", "shared")),
                              ("next_action", ("target", "online"))):
            if getattr(config, name) not in allowed:
                raise ValueError(f"config.{name} must be one of {allowed}, got {getattr(config, name)!r}.")
        self.own_projection = config.actor_projection == "own"
        encoder = PixelEncoder(in_channels, image_size, config.encoder_layers, config.num_filters, config.feature_dim,
                               precision=config.precision, channels_last=config.channels_last,
                               pixel_offset=config.pixel_offset, last_relu=config.last_conv_relu)
        bounds = None if config.log_std_bounds is None else tuple(config.log_std_bounds)
        self.actor = make_actor(action_spec, config.feature_dim, config.hidden_dim, actor_input(clean_feature),
                                log_std_bounds=bounds,
                                projection_from=encoder.trunk_dim if self.own_projection else None)
        self.qvalue = make_qvalue(action_spec, config.feature_dim, config.hidden_dim, clean_feature)
        if config.init == "dmcgb":
            dmcgb_init_(encoder)
            dmcgb_init_(self.actor)
        self.encoder = TensorDictModule(encoder, in_keys=[PIXELS], out_keys=[clean_feature])
        self.target_encoder = copy.deepcopy(self.encoder).requires_grad_(False)
        if config.compile:
            self.encoder.module.compile()
            self.target_encoder.module.compile()
        terms = ("consistency", "lmbda", "detach_clean_q", "detach_policy_action", "reduce_heads", "clean_action")
        self.loss = PAQCLoss(
            self.actor,
            self.qvalue,
            **{name: getattr(config, name) for name in terms},  # the consistency term's options, as named
            loss_function="l2",
            alpha_init=config.init_temperature,
            action_spec=action_spec,
            target_entropy="auto",  # -|A|
        )
        aug = next((v for k, v in self.views.items() if k != PIXELS), None)
        self.loss.set_keys(observation=clean_feature, observation_aug=aug, actor_observation=actor_input(clean_feature),
                           actor_observation_aug=None if aug is None else actor_input(aug))
        self.loss.make_value_estimator(gamma=config.gamma)
        _ = self.loss.target_entropy  # SACLoss registers this buffer lazily: make state dicts match now
        self.target_qvalue_updater = SoftUpdate(self.loss, tau=config.critic_tau)
        if config.init == "dmcgb":  # SACLoss re-draws its Q copies (uniform within each weight's range): init each
            for copy_params in self.loss.qvalue_network_params.unbind(0):
                with copy_params.to_module(self.qvalue):
                    dmcgb_init_(self.qvalue)
            self.loss.target_qvalue_network_params.data.update_(self.loss.qvalue_network_params.data)  # targets = online
        # What the collector and the evaluator run: the online encoder (its conv trunk only, for an actor with its
        # own projection) then the actor, on raw uint8 pixels.
        reads = _ConvFeatures(encoder) if self.own_projection else encoder
        self.policy = TensorDictSequential(
            TensorDictModule(reads, in_keys=[PIXELS], out_keys=[actor_input(clean_feature)]), self.actor)

        adam = torch.optim.Adam
        self.critic_optim = adam(
            [*self.loss.qvalue_network_params.values(True, True), *self.encoder.parameters()],
            lr=config.critic_lr, betas=(0.9, 0.999),
        )
        self.actor_optim = adam(
            list(self.loss.actor_network_params.values(True, True)), lr=config.actor_lr, betas=(0.9, 0.999)
        )
        self.alpha_optim = adam([self.loss.log_alpha], lr=config.alpha_lr, betas=(0.5, 0.999))
        #: every optimiser by name (what a checkpoint saves): critic, actor, alpha, then one per auxiliary
        self.optimizers: dict[str, torch.optim.Optimizer] = {
            "critic_optim": self.critic_optim, "actor_optim": self.actor_optim, "alpha_optim": self.alpha_optim,
        }
        if config.batch_size is not None and (not isinstance(config.batch_size, int) or config.batch_size < 1):
            raise ValueError(f"config.batch_size must be None or an int >= 1, got {config.batch_size!r}.")
        self.update_views = nn.ModuleDict()
        self.auxiliaries = nn.ModuleDict()
        for name, term in (auxiliaries or {}).items():
            self.add_auxiliary(name, term)
        self.register_buffer("num_updates", torch.zeros((), dtype=torch.long))
        self._encoded: TensorDictBase | None = None  # the rows the last losses() encoded (critic_first reads them)

    def add_auxiliary(self, name: str, term: AuxiliaryLoss) -> None:
        """Compose an extra loss term into the update, with an optimiser ``"<name>_optim"`` for its own parameters."""
        if not isinstance(term, AuxiliaryLoss):
            raise TypeError(f"auxiliary {name!r} must be an AuxiliaryLoss, got {type(term).__name__}")
        if name in self.auxiliaries:
            raise ValueError(f"an auxiliary named {name!r} is already composed")
        shared = [p for group in self.optimizers.values() for g in group.param_groups for p in g["params"]]
        own = term.own_parameters(shared)
        self.auxiliaries[name] = term
        if own:
            self.optimizers[f"{name}_optim"] = torch.optim.Adam(own, lr=term.lr, betas=term.betas)

    def add_view(self, name: str, module: nn.Module) -> None:
        """Compose a module ``batch -> batch`` that runs at the start of every update, before :meth:`encode`.

        It writes a view computed from the agent's *current* networks (SGQN masks the frames with the critic's
        attribution); map its frames key to a feature key in ``config.views`` to encode it. Views run in the
        order they were added, on the rows the SAC loss uses.
        """
        if not isinstance(module, nn.Module):
            raise TypeError(f"view {name!r} must be an nn.Module (batch -> batch), got {type(module).__name__}")
        if name in self.update_views:
            raise ValueError(f"a view named {name!r} is already composed")
        self.update_views[name] = module

    def encode(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Write the features every view needs, running the online encoder once per view, the target once.

        The online encoder sees each present view (clean, augmented), with gradient: the critic loss trains
        it through these features. It writes the critic's features and, under ``("actor_input", <feature key>)``,
        what the actor reads: the conv trunk's output for an actor with its own projection (``actor_projection=
        "own"``, DMControl-GB's; the actor's losses read it detached), or the critic's features (``"shared"``).
        The target encoder sees the next frames, without gradient, for the target Q heads; the TD target's next
        action reads the target encoder's output there too (``next_action="target"``: one encoder pass fewer) or
        the online encoder's (``"online"``, DMControl-GB's). Views are encoded one call each rather than
        concatenated into one batch: on CPU the concatenated batch was the slower of the two
        (``results/bench/implementation_choices.md``); on a GPU the difference is a kernel launch.
        """
        encoder, own = self.encoder.module, self.own_projection
        for pixels_key, feature_key in self.views.items():
            if pixels_key in tensordict.keys(True):
                pixels = tensordict.get(pixels_key)
                trunk, features = encoder.trunk_and_features(pixels) if own else (None, encoder(pixels))
                tensordict.set(feature_key, features)
                tensordict.set(actor_input(feature_key), trunk if own else features)
        clean = self.views[PIXELS]
        with torch.no_grad():
            nxt = tensordict.get(("next", PIXELS))
            target = self.target_encoder.module
            if own and self.config.next_action == "target":
                trunk, features = target.trunk_and_features(nxt)
            else:
                trunk, features = None, target(nxt)
            tensordict.set(("next", clean), features)
            if self.config.next_action == "online":
                trunk, features = (encoder.conv_features(nxt), None) if own else (None, encoder(nxt))
            tensordict.set(("next", *actor_input(clean)), trunk if own else features)
        return tensordict

    def losses(self, batch: TensorDictBase, update: int | None = None) -> TensorDictBase:
        """Every term of one update on ``batch``: the SAC loss's entries, then the joint auxiliaries' that run at
        ``update`` (default: the next update), all on the batch encoded once.

        With ``config.batch_size`` set, the views, the encoder and the SAC loss see the first ``batch_size`` rows
        and the auxiliaries the whole batch (its frames; features exist for those rows only).
        """
        return self._losses(batch, update)[0]

    def _losses(self, batch: TensorDictBase, update: int | None) -> tuple[TensorDictBase, TensorDictBase]:
        """:meth:`losses`, and the batch the auxiliaries read."""
        update = int(self.num_updates) + 1 if update is None else update
        rows = self.config.batch_size
        sac_batch = batch if rows is None or rows >= batch.shape[0] else batch[:rows]
        for view in self.update_views.values():
            sac_batch = view(sac_batch)
        sac_batch = self.encode(sac_batch)
        self._encoded = sac_batch  # what step() recomputes the actor's loss on, with config.critic_first
        out = self.loss(sac_batch)
        aux_batch = batch if rows is not None and rows < batch.shape[0] else sac_batch
        for name, term in self.auxiliaries.items():
            if term.runs_at(update) and not term.separate:
                _merge(out, term(aux_batch), name)
        return out, aux_batch

    def step(self, out: TensorDictBase, update: int) -> None:
        """Backward and optimiser steps for the terms ``out`` of the ``update``-th update, then target updates.

        With ``config.critic_first`` (DMControl-GB's order) the critic (and the auxiliaries) step first, then the
        actor and temperature losses are computed again, on the rows :meth:`losses` encoded, with the stepped Q
        heads (and the features encoded before the step: DMControl-GB encodes the frames again there), and step;
        ``out``'s ``loss_actor``, ``loss_alpha`` and ``entropy`` become those. Otherwise one backward pass serves
        every term.
        """
        update_actor = update % self.config.actor_update_freq == 0
        critic_loss = sum(v for k, v in out.items() if k.startswith("loss_") and k not in ACTOR_TERMS)
        ran = [name for name, term in self.auxiliaries.items() if term.runs_at(update) and not term.separate]
        critic_names = ["critic_optim"] + [f"{name}_optim" for name in ran if f"{name}_optim" in self.optimizers]
        if not update_actor:
            self._backward_step(critic_loss, critic_names)
        elif not self.config.critic_first:
            self._backward_step(critic_loss + out["loss_actor"] + out["loss_alpha"],
                                critic_names + ["actor_optim", "alpha_optim"])
        else:
            if self._encoded is None:
                raise RuntimeError("step() with config.critic_first needs the batch losses() encoded: call losses first.")
            self._backward_step(critic_loss, critic_names)
            loss_actor, metadata = self.loss.actor_loss(self._encoded)
            loss_alpha = self.loss.alpha_loss(metadata["log_prob"]).mean()
            self._backward_step(loss_actor + loss_alpha, ["actor_optim", "alpha_optim"])
            out.update({"loss_actor": loss_actor, "loss_alpha": loss_alpha, "entropy": -metadata["log_prob"].mean()})
        for name in ran:
            self.auxiliaries[name].after_step()
        if update % self.config.target_update_freq == 0:
            self.target_qvalue_updater.step()
            with torch.no_grad():
                for p_target, p in zip(self.target_encoder.parameters(), self.encoder.parameters()):
                    p_target.lerp_(p, self.config.encoder_tau)

    def step_separate(self, batch: TensorDictBase, update: int) -> TensorDictBase:
        """Run and step each ``separate`` auxiliary due at the ``update``-th update on ``batch``; their entries."""
        out = TensorDict()
        for name, term in self.auxiliaries.items():
            if not (term.separate and term.runs_at(update)):
                continue
            terms = term(batch)
            optim = self.optimizers[f"{name}_optim"]
            optim.zero_grad(set_to_none=True)
            sum(v for k, v in terms.items() if k.startswith("loss_")).backward()
            if term.max_grad_norm is not None:
                params = [p for group in optim.param_groups for p in group["params"]]
                torch.nn.utils.clip_grad_norm_(params, term.max_grad_norm)
            optim.step()
            term.after_step()
            _merge(out, terms, name)
        return out

    def _backward_step(self, loss: torch.Tensor, names: list[str]) -> None:
        optims = [self.optimizers[n] for n in names]
        for optim in optims:
            optim.zero_grad(set_to_none=True)
        loss.backward()
        for optim in optims:
            optim.step()

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One gradient update on a sampled batch; returns the metrics (every loss term, alpha, Q stats)."""
        self.num_updates += 1
        update = int(self.num_updates)
        out, aux_batch = self._losses(batch, update)
        self.step(out, update)
        _merge(out, self.step_separate(aux_batch, update), "separate auxiliaries")
        return {k: float(v.detach()) for k, v in out.items()}

    @property
    def in_channels(self) -> int:
        """Channels of the stacked frames the encoder reads."""
        return self.encoder.module.in_channels
