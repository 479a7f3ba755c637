"""An invariance probe: how far an encoder's features move when only the look of the same states changes.

Each state is seen twice: as the training env renders it and in a changed view (an augmentation of the same
frames, a clip pasted behind the agent, or a test look rendered from the same seed and the same actions, so the
same physics). The probe's ratio for a view is

    mean_i |f(x_i) - f(v_i)|  /  mean_i |f(x_i) - f(x_j(i))|

with ``f`` the features the policy's actor reads, ``x_i`` the clean stacked frames, ``v_i`` the same state in
the view and ``x_j(i)`` a different clean state of the same rollout: 0 means the change is invisible to the
encoder, 1 that it moves the features as far as a change of state does. The action gap is the mean absolute
difference of the deterministic actions ``|mu(x_i) - mu(v_i)|``.

Views:

- ``own``: the run's own sampling-time augmentation (what it trained on), on the clean frames and the agent's
  ground-truth mask;
- ``still``: test clip frames pasted behind the ground-truth mask, one frame for the whole stack;
- ``moving``: the same clips, consecutive frames across the stack (held-out photographs, panned, when the test
  source has no clips);
- each test look (``video_hard``, ``color_hard``, ...): the look's env, same seed, same actions.

A probe reads a run long before returns do: a variant whose encoder stays as far from invariance as SAC's is
unlikely to generalise better than SAC.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda.data.background_source import BackgroundSource
from torchrl_pqda.data.backgrounds import ImageFolderBackground, VideoFolderBackground
from torchrl_pqda.keys import MASK, PIXELS, PIXELS_AUG
from torchrl_pqda.media import FrameSource
from torchrl_pqda.transforms.fbda_ablations import BackgroundReplace

__all__ = ["InvarianceProbe", "ProbeRollouts", "invariance_ratio", "make_probe", "test_frames_source"]

EnvFactory = Callable[[str, int], EnvBase]


def invariance_ratio(clean: torch.Tensor, view: torch.Tensor, generator: torch.Generator | None = None) -> float:
    """``mean |f(x_i) - f(v_i)| / mean |f(x_i) - f(x_j)|`` over rows ``[N, D]``, ``j`` a random other row.

    Examples:
        >>> import torch
        >>> x = torch.randn(64, 8, generator=torch.Generator().manual_seed(0))
        >>> invariance_ratio(x, x)
        0.0
        >>> round(invariance_ratio(x, x.flip(0)), 1)  # a view that is another state's features: about 1
        1.0
    """
    if clean.shape != view.shape or clean.ndim != 2 or clean.shape[0] < 2:
        raise ValueError(f"expected two [N >= 2, D] feature tensors of one shape, got {tuple(clean.shape)} "
                         f"and {tuple(view.shape)}")
    n = clean.shape[0]
    perm = torch.randperm(n, generator=generator)
    other = torch.empty(n, dtype=torch.long)
    other[perm] = perm.roll(1)  # a derangement: every row is paired with another one
    paired = (clean - view).norm(dim=1).mean()
    apart = (clean - clean[other]).norm(dim=1).mean()
    return float(paired / apart.clamp_min(1e-12))


class _ReplayActions(nn.Module):
    """A policy that plays back a recorded action sequence, one per call (the same physics in another look)."""

    def __init__(self, actions: torch.Tensor) -> None:
        super().__init__()
        self.actions, self.t = actions, 0

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td.set("action", self.actions[self.t])
        self.t += 1
        return td


class InvarianceProbe:
    """The probe's ratios and action gaps for a policy, on one seeded rollout (see the module docstring).

    Args:
        make_env: ``(look, seed) -> env`` with the training env's settings (e.g.
            :func:`~torchrl_pqda.evaluation.mode_env_factory`), for the test looks.
        make_clean_env: ``seed -> env`` of the training look with the ground-truth mask under ``"mask"``
            (stacked like the pixels), for the clean rollout.
        looks: test looks rendered from the same seed and actions.
        test_frames: the clips (or held-out images) pasted behind the agent for ``still`` and ``moving``; ``None``
            leaves both out.
        own: the run's sampling-time augmentations (callables on a batch with ``"pixels"`` and ``"mask"`` that
            write ``"pixels_aug"``, or shift ``"pixels"`` in place); empty leaves ``own`` out.
        steps: agent steps of the rollout (within one episode: the looks then need no reset).
        seed: the rollout's env seed.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> probe = InvarianceProbe(lambda look, seed: None, lambda seed: None, looks=[], test_frames=None)
        >>> probe.views  # nothing to compare without looks, clips or an augmentation
        []
    """

    def __init__(
        self,
        make_env: EnvFactory,
        make_clean_env: Callable[[int], EnvBase],
        looks: Sequence[str] = (),
        test_frames: BackgroundSource | None = None,
        own: Sequence[Callable[[TensorDictBase], TensorDictBase]] = (),
        steps: int = 100,
        seed: int = 0,
    ) -> None:
        if not isinstance(steps, int) or steps < 2:
            raise ValueError(f"steps must be an int >= 2 (pairs of states are compared), got {steps!r}")
        self.make_env, self.make_clean_env = make_env, make_clean_env
        self.looks, self.own, self.steps, self.seed = list(looks), list(own), steps, seed
        self.pasted: dict[str, BackgroundReplace] = {}
        if test_frames is not None:
            moving = "video" if test_frames.is_video else "pan"
            for name, motion in (("still", "static"), ("moving", moving)):
                self.pasted[name] = BackgroundReplace(background=test_frames, motion=motion, seed=seed)

    @property
    def views(self) -> list[str]:
        """The names of the views this probe compares, in order."""
        return (["own"] if self.own else []) + list(self.pasted) + self.looks

    @torch.no_grad()
    def frames(self, policy: nn.Module) -> dict[str, torch.Tensor]:
        """The clean stacked frames of one deterministic rollout and every view of the same states (uint8)."""
        clean_env = self.make_clean_env(self.seed)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = clean_env.rollout(self.steps, policy, break_when_any_done=False)
        clean_env.close()
        clean = TensorDict(pixels=rollout[PIXELS], mask=rollout[MASK], batch_size=rollout.shape[:1])
        out = {"clean": clean[PIXELS]}
        if self.own:
            view = clean.clone()
            for transform in self.own:
                view = transform(view)
            out["own"] = view.get(PIXELS_AUG, view[PIXELS])
        for name, paste in self.pasted.items():
            out[name] = paste(clean.clone())[PIXELS_AUG]
        for look in self.looks:
            env = self.make_env(look, self.seed)
            replay = env.rollout(self.steps, _ReplayActions(rollout["action"]), break_when_any_done=False)
            env.close()
            if not torch.equal(replay["next", "reward"], rollout["next", "reward"]):
                raise RuntimeError(f"look {look!r} did not replay the clean rollout's physics (its rewards differ): "
                                   "the probe needs a look that changes only what is rendered")
            out[look] = replay[PIXELS]
        return out

    @torch.no_grad()
    def __call__(self, policy: nn.Module) -> dict[str, float]:
        """``{"ratio_<view>": ..., "action_gap_<view>": ...}`` for every view, on ``policy`` (pixels -> action,
        its first module writing the features the actor reads)."""
        features_of = policy[0]  # encoder (or conv trunk), then the actor
        frames = self.frames(policy)

        def run(pixels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            td = features_of(TensorDict(pixels=pixels, batch_size=pixels.shape[:1]))
            feature = td.get(features_of.out_keys[0]).float().flatten(1)
            with set_exploration_type(ExplorationType.DETERMINISTIC):
                action = policy(TensorDict(pixels=pixels, batch_size=pixels.shape[:1]))["action"]
            return feature, action

        f_clean, a_clean = run(frames.pop("clean"))
        out = {}
        for name, pixels in frames.items():
            f_view, a_view = run(pixels)
            out[f"ratio_{name}"] = invariance_ratio(f_clean, f_view, torch.Generator().manual_seed(self.seed))
            out[f"action_gap_{name}"] = float((a_clean - a_view).abs().mean())
        return out


class ProbeRollouts:
    """Several :class:`InvarianceProbe` rollouts of one policy, each on its own env seed (a video look's clip is
    the env seed modulo its clip count): one rollout reads a video look on one clip, which is too noisy to rank
    two runs; K consecutive seeds read K clips.

    Calling it gives each value's mean over the rollouts; :meth:`per_rollout` keeps every rollout's values.

    Examples:
        >>> probes = ProbeRollouts([InvarianceProbe(None, None, seed=s) for s in (42, 43)])
        >>> probes.seeds
        [42, 43]
    """

    def __init__(self, probes: Sequence[InvarianceProbe]) -> None:
        self.probes = list(probes)
        if not self.probes:
            raise ValueError("ProbeRollouts needs at least one probe, got none")
        if len({tuple(p.views) for p in self.probes}) != 1:
            # their mean is taken key by key
            raise ValueError(f"the rollouts' probes must compare the same views, got {[p.views for p in self.probes]}")

    @property
    def seeds(self) -> list[int]:
        """Each rollout's env seed, in order."""
        return [p.seed for p in self.probes]

    def per_rollout(self, policy: nn.Module) -> list[dict[str, float]]:
        """Each rollout's ``{"ratio_<view>": ..., "action_gap_<view>": ...}``, in the order of :attr:`seeds`."""
        return [probe(policy) for probe in self.probes]

    def __call__(self, policy: nn.Module) -> dict[str, float]:
        """Each value's mean over the rollouts."""
        rollouts = self.per_rollout(policy)
        return {key: sum(r[key] for r in rollouts) / len(rollouts) for key in rollouts[0]}


def test_frames_source(frames: FrameSource, image_size: int) -> BackgroundSource:
    """The pasted views' background: the first 60 frames of up to 10 test clips (or the held-out photographs) as
    a pool at ``image_size``."""
    if frames.is_still:
        return ImageFolderBackground(frames, pool_size=64, size=image_size)
    return VideoFolderBackground(frames, size=image_size, max_frames=60, max_videos=10)


def make_probe(cfg, sources, make_eval_env: EnvFactory) -> ProbeRollouts | None:
    """The probe of a training config (``eval.probe_steps`` agent steps; 0: ``None``): the run's own
    augmentation, the still and moving pasted test clips of ``video_hard``, and every look of ``eval.looks``, on
    ``eval.probe_rollouts`` consecutive env seeds from the eval env's (each rollout with its views built afresh,
    as a probe of its own)."""
    from torchrl_pqda.envs import make_env
    from torchrl_pqda.runner.factories import make_sampling_transforms
    from torchrl_pqda.transforms import GTMaskTransform

    steps = int(cfg["eval"].get("probe_steps") or 0)
    if not steps:
        return None
    rollouts = int(cfg["eval"].get("probe_rollouts") or 1)
    env_cfg = cfg["env"]

    def clean_env(seed: int) -> EnvBase:
        return make_env(env_cfg["task"], seed, frame_stack=env_cfg["frame_stack"],
                        action_repeat=env_cfg["action_repeat"], image_size=env_cfg["image_size"],
                        render_quality=env_cfg["render_quality"], mask=GTMaskTransform)

    test_frames = test_frames_source(sources.video_frames("video_hard"), int(env_cfg["image_size"]))
    first = int(cfg["seed"]) + int(cfg["eval"]["seed_offset"])
    return ProbeRollouts([
        InvarianceProbe(make_eval_env, clean_env, looks=list(cfg["eval"]["looks"]), test_frames=test_frames,
                        own=[t for t in make_sampling_transforms(cfg) if ("next", PIXELS) not in t.in_keys],
                        steps=steps, seed=first + k)
        for k in range(rollouts)])
