"""Foreground masks at collection from an online background model per env (PQDA eq. 1-2, and our colour methods)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import cv2
import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Bounded, Composite
from torchrl.envs import Transform

from torchrl_pqda.transforms.mask_models import (
    ColourChangeModel,
    ColourMotionModel,
    MOG2Model,
    MOG2Params,
    ShadowHandling,
)

__all__ = ["GMMMaskTransform"]

MaskMethod = Literal["colour_change", "colour", "mog2"]
METHODS = ("colour_change", "colour", "mog2")
OnReset = Literal["keep", "fresh"]
WarmupMask = Literal["foreground", "background", "model"]


class GMMMaskTransform(Transform):
    """Writes a foreground mask beside each frame, from one online background model per environment.

    PQDA (eq. 1-2) runs Zivkovic's MOG2 on every observation at collection: each pixel's background is a
    ``M``-component Gaussian mixture over its last ``T`` values (eq. 2) and a pixel is foreground when the
    background model finds it unlikely (eq. 1): ``method="mog2"``. The default, ``"colour_change"``, is our
    design for the settings where per-pixel MOG2 fails (a tracking camera, one physics step per frame, objects
    re-placed at each reset): a one-mode per-pixel background, and colour statistics learnt across episodes.
    The mask is computed once per frame and stored with it in the replay buffer; nothing recomputes it at
    sampling.

    The transform reads uint8 CHW frames ``[*B, C, H, W]`` (``C`` 3 or 1) and writes a uint8 ``{0, 1}`` mask
    ``[*B, 1, H, W]`` (1 = foreground). Put it after the HWC->CHW permute and before ``CatFrames`` (which stacks
    the masks like the frames). Each batch row (each environment of a batched env, or the single env) has its
    own model, built lazily from the first frame it sees.

    * Inside ``ParallelEnv`` / ``SerialEnv`` workers, each worker's copy has its own models (clones and
      unpickled copies start fresh; OpenCV objects are never shared nor pickled).
    * On a batched env, a partial reset (``"_reset"`` mask) restarts (``on_reset="fresh"``) and feeds only the
      rows being reset; the other rows are not fed twice and keep their last mask.
    * At an episode boundary the reset frame is fed to the row's model: with ``on_reset="keep"`` (default)
      the model carries over from the previous episode (the training look is fixed, so what it learnt still
      holds, and ``"colour_change"`` learns objects re-placed at each reset from it); with
      ``on_reset="fresh"`` a new model is built and warms up again.

    Args:
        in_keys: the pixel key, one key. Defaults to ``["pixels"]``.
        out_keys: the mask key, one key. Defaults to ``["mask"]``.
        method: the background model (each one in ``torchrl_pqda/transforms/mask_models/``; their IoU against
            the ground truth and cost per setting are in ``results/masks/``, made by ``bench/mask_quality.py``).
            ``"colour_change"`` (default): colours that often differ strongly from a per-pixel running-median
            background, learnt across episodes
            (:class:`~torchrl_pqda.transforms.mask_models.colour_change.ColourChangeModel`); it runs no
            mixture, so the MOG2 arguments below do not apply to it. ``"colour"``: MOG2's per-pixel motion cue
            pooled over a chromaticity histogram
            (:class:`~torchrl_pqda.transforms.mask_models.colour_motion.ColourMotionModel`). ``"mog2"``:
            OpenCV's MOG2 alone, the paper's mask (eq. 1-2). The two colour methods need RGB.
        history: ``T`` in eq. 2, frames the background mixture is estimated from (OpenCV default 500).
        var_threshold: ``c_thr`` in eq. 1, MOG2's squared Mahalanobis threshold (OpenCV default 16).
        n_mixtures: ``M`` in eq. 2, Gaussian components per pixel (OpenCV default 5).
        learning_rate: mixture update rate in ``[0, 1]``; ``-1`` (default) is OpenCV's automatic
            ``1 / min(frames seen, T)``.
        detect_shadows: let MOG2 label shadows (darker copies of the background) separately.
        shadows: whether a detected shadow counts as ``"background"`` (default) or ``"foreground"``.
        colour_ratio: ``"colour"`` only: how many times the background's motion rate a colour's rate must
            exceed to be foreground.
        change_threshold: ``"colour_change"`` only: per-channel difference (0-255) from a pixel's background
            above which the pixel changed.
        warmup_frames: frames a fresh model sees before its mask is used. The paper leaves warm-up open;
            during it the transform writes ``warmup_mask``.
        warmup_mask: the mask written during warm-up: ``"foreground"`` (all ones, default: augmentation then
            keeps the whole frame, so the agent is never painted over), ``"background"`` (all zeros) or
            ``"model"`` (the model's own, unreliable, mask).
        on_reset: ``"keep"`` or ``"fresh"``, see above.
        reset_key: the env's reset key; inferred from the parent env when ``None``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> t = GMMMaskTransform(method="mog2", warmup_frames=0)
        >>> frame = torch.zeros(3, 32, 32, dtype=torch.uint8)
        >>> for _ in range(20):  # a still, black background
        ...     out = t(TensorDict(pixels=frame.clone(), batch_size=[]))
        >>> frame[:, 8:16, 8:16] = 255  # an object appears
        >>> mask = t(TensorDict(pixels=frame, batch_size=[]))["mask"]
        >>> mask.shape, mask.dtype, int(mask.sum())
        (torch.Size([1, 32, 32]), torch.uint8, 64)
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        *,
        method: MaskMethod = "colour_change",
        history: int = 500,
        var_threshold: float = 16.0,
        n_mixtures: int = 5,
        learning_rate: float = -1.0,
        detect_shadows: bool = True,
        shadows: ShadowHandling = "background",
        colour_ratio: float = 3.0,
        change_threshold: float = 50.0,
        warmup_frames: int = 10,
        warmup_mask: WarmupMask = "foreground",
        on_reset: OnReset = "keep",
        reset_key: NestedKey | None = None,
    ):
        in_keys = ["pixels"] if in_keys is None else list(in_keys)
        out_keys = ["mask"] if out_keys is None else list(out_keys)
        if len(in_keys) != 1 or len(out_keys) != 1:
            raise ValueError(
                f"GMMMaskTransform takes one pixel key and one mask key, got in_keys={in_keys}, "
                f"out_keys={out_keys}."
            )
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}.")
        if colour_ratio <= 0:
            raise ValueError(f"colour_ratio must be > 0, got {colour_ratio}.")
        if not 0 < change_threshold < 255:
            raise ValueError(f"change_threshold must be in (0, 255), got {change_threshold}.")
        if warmup_frames < 0:
            raise ValueError(f"warmup_frames must be >= 0, got {warmup_frames}.")
        if warmup_mask not in ("foreground", "background", "model"):
            raise ValueError(f"warmup_mask must be 'foreground', 'background' or 'model', got {warmup_mask!r}.")
        if on_reset not in ("keep", "fresh"):
            raise ValueError(f"on_reset must be 'keep' or 'fresh', got {on_reset!r}.")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.method = method
        self.mog2_params = MOG2Params(
            history=history, var_threshold=var_threshold, n_mixtures=n_mixtures,
            learning_rate=learning_rate, detect_shadows=detect_shadows, shadows=shadows,
        )
        self.colour_ratio = colour_ratio
        self.change_threshold = change_threshold
        self.warmup_frames = warmup_frames
        self.warmup_mask = warmup_mask
        self.on_reset = on_reset
        if reset_key is not None:
            self._reset_key = reset_key
        self._fresh_state()

    # -- per-env state ---------------------------------------------------------------------------------------

    def _fresh_state(self) -> None:
        # One model per flattened batch row; OpenCV objects, so never pickled nor shared between copies.
        self._models: list = []
        self._seen: list[int] = []  # frames fed to each row's current model (warm-up counter)
        self._last_mask: torch.Tensor | None = None  # [N, 1, H, W], for rows a partial reset leaves alone

    def _new_model(self):
        if self.method == "colour_change":
            return ColourChangeModel(change_threshold=self.change_threshold)
        if self.method == "colour":
            return ColourMotionModel(self.mog2_params, ratio=self.colour_ratio)
        return MOG2Model(self.mog2_params)

    def reset_models(self) -> None:
        """Forgets every background model (the next frame of each row starts a fresh one)."""
        self._fresh_state()

    def clone(self):
        copy = super().clone()
        copy._fresh_state()
        return copy

    def __getstate__(self):
        state = super().__getstate__()
        state["_models"], state["_seen"], state["_last_mask"] = [], [], None
        return state

    @property
    def reset_key(self) -> NestedKey:
        key = self.__dict__.get("_reset_key")
        if key is None:
            parent = self.parent
            keys = parent.reset_keys if parent is not None else ["_reset"]
            if len(keys) != 1:
                raise RuntimeError(f"Env has several reset keys {keys}; pass reset_key= to GMMMaskTransform.")
            key = self._reset_key = keys[0]
        return key

    # -- validation ------------------------------------------------------------------------------------------

    def _check_pixels(self, pixels: torch.Tensor) -> None:
        key = self.in_keys[0]
        if pixels.dtype != torch.uint8:
            raise TypeError(
                f"GMMMaskTransform expects uint8 pixels at {key!r}, got dtype {pixels.dtype}. Put it before any "
                "ToTensorImage/float conversion."
            )
        if pixels.ndim < 3 or pixels.shape[-3] not in (1, 3):
            hint = ""
            if pixels.ndim >= 3 and pixels.shape[-1] in (1, 3):
                hint = " It looks HWC: put a PermuteTransform((-1, -3, -2)) before GMMMaskTransform."
            raise ValueError(
                f"GMMMaskTransform expects CHW pixels [..., C, H, W] with C in (1, 3) at {key!r}, got shape "
                f"{tuple(pixels.shape)}.{hint}"
            )

    def _get_pixels(self, tensordict: TensorDictBase) -> torch.Tensor:
        key = self.in_keys[0]
        pixels = tensordict.get(key, None)
        if pixels is None:
            raise KeyError(
                f"GMMMaskTransform reads pixels at {key!r}, not found; keys present: "
                f"{list(tensordict.keys(include_nested=True, leaves_only=True))}. Pass in_keys=[...]."
            )
        self._check_pixels(pixels)
        if self.method != "mog2" and pixels.shape[-3] != 3:
            raise ValueError(
                f"method={self.method!r} needs RGB pixels at {key!r}, got {pixels.shape[-3]} channel(s); "
                "method='mog2' takes greyscale."
            )
        return pixels

    # -- masks -----------------------------------------------------------------------------------------------

    def _masks(self, pixels: torch.Tensor, rows: torch.Tensor | None) -> torch.Tensor:
        """Feeds the frames of ``rows`` (all rows when ``None``) to their models; returns all rows' masks."""
        batch = pixels.shape[:-3]
        c, h, w = pixels.shape[-3:]
        flat = pixels.reshape(-1, c, h, w)
        n = flat.shape[0]
        if len(self._models) != n or self._last_mask is None or self._last_mask.shape[-2:] != (h, w):
            if self._models:
                raise RuntimeError(
                    f"GMMMaskTransform saw {len(self._models)} envs of {tuple(self._last_mask.shape[-2:])} frames "
                    f"and now {n} of {(h, w)}; call reset_models() before reusing it elsewhere."
                )
            self._models = [None] * n
            self._seen = [0] * n
            self._last_mask = torch.ones(n, 1, h, w, dtype=torch.uint8)
        todo = range(n) if rows is None else rows.reshape(-1).nonzero().flatten().tolist()
        frames = flat.detach().cpu().numpy()
        last = self._last_mask.numpy()  # shares memory with the tensor
        for i in todo:
            if self._models[i] is None:
                self._models[i] = self._new_model()
                self._seen[i] = 0
            # [H, W, C] for OpenCV: cv2.merge interleaves the planes several times faster than a torch permute
            frame = cv2.merge(tuple(frames[i])) if c > 1 else frames[i, 0, :, :, None]
            self._seen[i] += 1
            if self._seen[i] <= self.warmup_frames and self.warmup_mask != "model":
                self._models[i].apply(frame)
                last[i, 0] = 1 if self.warmup_mask == "foreground" else 0
            else:
                last[i, 0] = self._models[i].apply(frame)  # eq. 1 (see mask_models/)
        return self._last_mask.clone().reshape(*batch, 1, h, w).to(pixels.device)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        pixels = self._get_pixels(next_tensordict)
        next_tensordict.set(self.out_keys[0], self._masks(pixels, rows=None))
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Masks a tensordict outside an env: every row's frame is fed to that row's model, in call order."""
        return self._call(tensordict)

    def _rows_to_reset(self, tensordict: TensorDictBase | None, batch: torch.Size) -> torch.Tensor:
        # The env's "_reset" entry says which rows restart (a partial reset); without one, all rows do.
        # (TorchRL's own helper for this, torchrl.envs.transforms.utils._get_reset, is private.)
        flags = None if tensordict is None else tensordict.get(self.reset_key, None)
        if flags is None:
            return torch.ones(batch, dtype=torch.bool)
        return flags.reshape(*batch, -1).any(-1).cpu()  # "_reset" may carry a trailing [1]

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        pixels = self._get_pixels(tensordict_reset)
        batch = pixels.shape[:-3]
        rows = self._rows_to_reset(tensordict, batch)
        if self.on_reset == "fresh" and self._models:
            for i in rows.reshape(-1).nonzero().flatten().tolist():
                self._models[i] = None
        tensordict_reset.set(self.out_keys[0], self._masks(pixels, rows=rows))
        return tensordict_reset

    # -- specs -----------------------------------------------------------------------------------------------

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        key = self.in_keys[0]
        if key not in observation_spec.keys(include_nested=True):
            raise KeyError(
                f"GMMMaskTransform reads pixels at {key!r}, which the env's observation spec lacks; it has "
                f"{list(observation_spec.keys(include_nested=True, leaves_only=True))}."
            )
        spec = observation_spec[key]
        if spec.dtype != torch.uint8:
            raise TypeError(f"GMMMaskTransform expects uint8 pixels at {key!r}, the spec says {spec.dtype}.")
        shape = spec.shape
        if len(shape) < 3 or shape[-3] not in (1, 3):
            hint = " It looks HWC: put a PermuteTransform((-1, -3, -2)) first." if shape[-1:] in ((1,), (3,)) else ""
            raise ValueError(
                f"GMMMaskTransform expects CHW pixels [..., C, H, W] with C in (1, 3) at {key!r}, the spec's "
                f"shape is {tuple(shape)}.{hint}"
            )
        observation_spec[self.out_keys[0]] = Bounded(
            low=0, high=1, shape=(*shape[:-3], 1, *shape[-2:]), dtype=torch.uint8, device=spec.device
        )
        return observation_spec

    def __repr__(self) -> str:
        p = self.mog2_params
        return (
            f"{type(self).__name__}(in_keys={self.in_keys}, out_keys={self.out_keys}, method={self.method!r}, "
            f"history={p.history}, var_threshold={p.var_threshold}, n_mixtures={p.n_mixtures}, "
            f"warmup_frames={self.warmup_frames}, on_reset={self.on_reset!r})"
        )
