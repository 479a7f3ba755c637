"""The pixel SAC agent: encoder, heads, loss, optimisers and the update step, wired once for the recipe.

One update (DMControl-GB's SAC schedule):

1. the encoder runs **once per view** (clean, augmented), with gradient, and the target encoder runs once on
   the next frames without gradient (:meth:`PixelSAC.encode`);
2. the loss (:class:`~torchrl_pqda.objectives.PAQCLoss`, a ``SACLoss``) reads those features;
3. the critic optimiser steps the Q heads *and* the encoder every update; the actor and temperature step
   every ``actor_update_freq`` updates; the target Q heads (tau 0.01) and target encoder (tau 0.05) are
   soft-updated every ``target_update_freq`` updates.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from tensordict.nn.common import NestedKey
from torch import nn
from torchrl.data import Bounded, TensorSpec
from torchrl.objectives import SoftUpdate

from torchrl_pqda.modules.encoder import PixelEncoder
from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.objectives.paqc import Consistency, PAQCLoss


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
    reduce_heads: Literal["mean", "min"] = "mean"
    views: dict = field(default_factory=lambda: {"pixels": "feature", "pixels_aug": "feature_aug"})


class PixelSAC(nn.Module):
    """Pixel SAC (optionally with a Q-consistency term) on TorchRL's ``SACLoss``.

    Args:
        action_spec: the env's bounded action spec.
        in_channels: channels of the stacked frames (``3 * frame_stack``).
        image_size: frame height and width.
        config: hyper-parameters (:class:`SACConfig`).

    Examples:
        >>> import torch
        >>> from torchrl.data import Bounded
        >>> agent = PixelSAC(Bounded(-1, 1, shape=(1,)), in_channels=9, image_size=84)
        >>> from tensordict import TensorDict
        >>> td = TensorDict(pixels=torch.zeros(2, 9, 84, 84, dtype=torch.uint8), batch_size=[2])
        >>> agent.policy(td)["action"].shape
        torch.Size([2, 1])
    """

    def __init__(
        self,
        action_spec: TensorSpec,
        in_channels: int = 9,
        image_size: int = 84,
        config: SACConfig | None = None,
    ) -> None:
        super().__init__()
        self.config = config = config or SACConfig()
        self.action_spec = action_spec
        if "pixels" not in config.views:
            raise ValueError(f"config.views must map the clean 'pixels' key to a feature key, got {config.views}.")
        self.views: dict[NestedKey, NestedKey] = dict(config.views)
        clean_feature = self.views["pixels"]
        encoder = PixelEncoder(in_channels, image_size, config.encoder_layers, config.num_filters, config.feature_dim)
        self.encoder = TensorDictModule(encoder, in_keys=["pixels"], out_keys=[clean_feature])
        self.target_encoder = copy.deepcopy(self.encoder).requires_grad_(False)
        self.actor = make_actor(action_spec, config.feature_dim, config.hidden_dim, clean_feature)
        self.qvalue = make_qvalue(action_spec, config.feature_dim, config.hidden_dim, clean_feature)
        self.loss = PAQCLoss(
            self.actor,
            self.qvalue,
            consistency=config.consistency,
            lmbda=config.lmbda,
            detach_clean_q=config.detach_clean_q,
            detach_policy_action=config.detach_policy_action,
            reduce_heads=config.reduce_heads,
            loss_function="l2",
            alpha_init=config.init_temperature,
            action_spec=action_spec,
            target_entropy="auto",  # -|A|
        )
        aug_views = [v for k, v in self.views.items() if k != "pixels"]
        self.loss.set_keys(observation=clean_feature, observation_aug=aug_views[0] if aug_views else None)
        self.loss.make_value_estimator(gamma=config.gamma)
        _ = self.loss.target_entropy  # SACLoss registers this buffer lazily: make state dicts match now
        self.target_qvalue_updater = SoftUpdate(self.loss, tau=config.critic_tau)
        # What the collector and the evaluator run: online encoder then actor, on raw uint8 pixels.
        self.policy = TensorDictSequential(self.encoder, self.actor)

        adam = torch.optim.Adam
        self.critic_optim = adam(
            [*self.loss.qvalue_network_params.values(True, True), *self.encoder.parameters()],
            lr=config.critic_lr, betas=(0.9, 0.999),
        )
        self.actor_optim = adam(
            list(self.loss.actor_network_params.values(True, True)), lr=config.actor_lr, betas=(0.9, 0.999)
        )
        self.alpha_optim = adam([self.loss.log_alpha], lr=config.alpha_lr, betas=(0.5, 0.999))
        self.register_buffer("num_updates", torch.zeros((), dtype=torch.long))

    def encode(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Write the features every view needs, running the online encoder once per view, the target once.

        The online encoder sees each present view (clean, augmented), with gradient: the critic loss trains
        it through these features. The target encoder sees the next frames, without gradient: they only feed
        the TD target, where ``SACLoss`` also runs the actor on them for the next action (DMControl-GB runs
        the actor on online-encoder features there; one encoder pass fewer is our choice, per DESIGN). Views are encoded one call each rather than concatenated: on CPU a 2B batch crosses
        glibc's mmap threshold (32 MB activations at B=128), and the page faults made one 2B call 1.6x
        slower than two B calls here; on a GPU the difference is a kernel launch.
        """
        for pixels_key, feature_key in self.views.items():
            if pixels_key in tensordict.keys(True):
                tensordict.set(feature_key, self.encoder.module(tensordict.get(pixels_key)))
        with torch.no_grad():
            tensordict.set(("next", self.views["pixels"]), self.target_encoder.module(tensordict["next", "pixels"]))
        return tensordict

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One gradient update on a sampled batch; returns the metrics (every loss term, alpha, Q stats)."""
        self.num_updates += 1
        step = int(self.num_updates)
        update_actor = step % self.config.actor_update_freq == 0
        out = self.loss(self.encode(batch))
        critic_loss = out["loss_qvalue"] + sum(v for k, v in out.items() if k in ("loss_paqc", "loss_svea"))
        loss = critic_loss + (out["loss_actor"] + out["loss_alpha"] if update_actor else 0.0)
        optims = [self.critic_optim] + ([self.actor_optim, self.alpha_optim] if update_actor else [])
        for optim in optims:
            optim.zero_grad(set_to_none=True)
        loss.backward()
        for optim in optims:
            optim.step()
        if step % self.config.target_update_freq == 0:
            self.target_qvalue_updater.step()
            with torch.no_grad():
                for p_target, p in zip(self.target_encoder.parameters(), self.encoder.parameters()):
                    p_target.lerp_(p, self.config.encoder_tau)
        return {k: float(v.detach()) for k, v in out.items()}

    def full_state_dict(self) -> dict:
        """Modules, loss (targets, temperature) and optimiser states: everything needed to resume."""
        return {
            "modules": self.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "actor_optim": self.actor_optim.state_dict(),
            "alpha_optim": self.alpha_optim.state_dict(),
        }

    def load_full_state_dict(self, state: dict) -> None:
        self.load_state_dict(state["modules"])
        for name in ("critic_optim", "actor_optim", "alpha_optim"):
            getattr(self, name).load_state_dict(state[name])


def spec_from_bounds(low: Sequence[float], high: Sequence[float]) -> Bounded:
    """A float32 bounded action spec from its bounds (what a checkpoint stores instead of the env)."""
    low_t, high_t = torch.as_tensor(low, dtype=torch.float32), torch.as_tensor(high, dtype=torch.float32)
    return Bounded(low_t, high_t, shape=low_t.shape, dtype=torch.float32)


def save_agent_checkpoint(path: str | Path, agent: PixelSAC, cfg: dict, extra: dict | None = None) -> None:
    """Save an agent with what :func:`load_policy` needs to rebuild it (config, action bounds, channels)."""
    spec = agent.action_spec
    torch.save(
        {
            "cfg": cfg,
            "sac_config": asdict(agent.config),
            "action_low": spec.space.low.tolist(),
            "action_high": spec.space.high.tolist(),
            "in_channels": agent.encoder.module.in_channels,
            "image_size": cfg["env"]["image_size"],
            "agent": agent.full_state_dict(),
            **(extra or {}),
        },
        path,
    )


def load_agent(path: str | Path, device: torch.device | str = "cpu") -> tuple[PixelSAC, dict, dict]:
    """Rebuild a :class:`PixelSAC` from a checkpoint; returns ``(agent, cfg, checkpoint)``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"No checkpoint at {str(path)!r}.")
    ckpt = torch.load(path, map_location=device, weights_only=False)
    agent = PixelSAC(
        spec_from_bounds(ckpt["action_low"], ckpt["action_high"]),
        in_channels=ckpt["in_channels"],
        image_size=ckpt["image_size"],
        config=SACConfig(**ckpt["sac_config"]),
    ).to(device)
    agent.load_full_state_dict(ckpt["agent"])
    return agent, ckpt["cfg"], ckpt


def load_policy(path: str | Path, device: torch.device | str = "cpu") -> tuple[TensorDictModule, dict]:
    """The policy (``"pixels"`` -> ``"action"``) and training config stored in a recipe checkpoint.

    Run it under ``set_exploration_type(ExplorationType.DETERMINISTIC)`` for the mean action.
    """
    agent, cfg, _ = load_agent(path, device)
    return agent.policy.eval(), cfg
