"""Base class for sampling-time (replay-buffer) transforms.

The augmentations of this package (random shift, FBDA, the baselines) run when a batch is *sampled* from a
replay buffer, never inside an environment: they are random per sample, and in the paper's pipeline the clean
frames stay in the buffer while every update draws a fresh augmentation (eq. 3). This module holds what they share:

- their own seedable ``torch.Generator`` (never ``torch``'s global one, never keyed on ``self.training``: torchrl
  runs buffer transforms in ``eval()`` mode, and ``prefetch`` runs them in worker threads);
- a lock so that two prefetch threads never draw from the generator at the same time;
- a clear error when one is put inside a ``TransformedEnv`` (env-side ``_call`` / ``_reset`` / specs);
- input validation with errors naming the offending key, dtype or shape.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.envs.transforms import Transform

from torchrl_pqda.keys import PIXELS, PIXELS_AUG

__all__ = ["SamplingTransform", "check_uint8_frames", "frames_in_out", "key_list"]

_T = TypeVar("_T")


def key_list(
    value: NestedKey | Sequence[NestedKey] | None,
    default: Sequence[NestedKey],
    *,
    owner: str,
    name: str,
    names: Sequence[str] | None = None,
) -> list[NestedKey]:
    """``in_keys`` / ``out_keys`` as TorchRL takes them: a list of keys (a lone string key is accepted too).

    Nested keys go inside the list (``[("next", "pixels")]``): a bare tuple is read as a list of keys.

    Args:
        value: the argument as given (``None``: ``default``).
        default: the keys used when ``value`` is ``None``.
        owner: the transform's name, for the error message.
        name: ``"in_keys"`` or ``"out_keys"``, for the error message.
        names: what each key is for, when the transform takes exactly ``len(names)`` keys.

    Raises:
        ValueError: an empty list, or a count other than ``len(names)``.

    Examples:
        >>> key_list(None, ["pixels", "mask"], owner="FBDATransform", name="in_keys", names=("frames", "mask"))
        ['pixels', 'mask']
        >>> key_list("pixels_aug", [], owner="RandomOverlay", name="out_keys")
        ['pixels_aug']
    """
    keys = list(default) if value is None else [value] if isinstance(value, str) else list(value)
    if not keys or (names is not None and len(keys) != len(names)):
        wanted = f"{len(names)} key(s): {', '.join(names)}" if names is not None else "at least one key"
        raise ValueError(f"{owner}: {name} must name {wanted}; got {keys!r}")
    return keys


def check_uint8_frames(value: Any, key: NestedKey, *, multiple_of: int = 1) -> torch.Tensor:
    """Checks that ``value`` is a uint8 tensor shaped ``[*batch, C, H, W]`` with ``C % multiple_of == 0``.

    Args:
        value: the entry read from the tensordict.
        key: its key, for the error message.
        multiple_of: ``C`` must be a multiple of this (3 for stacked RGB frames).

    Returns:
        ``value``, unchanged.

    Raises:
        TypeError: not a tensor, or not uint8.
        ValueError: fewer than 3 dims, or a channel count that is not a multiple of ``multiple_of``.

    Examples:
        >>> import torch
        >>> x = check_uint8_frames(torch.zeros(2, 9, 84, 84, dtype=torch.uint8), "pixels", multiple_of=3)
        >>> x.shape
        torch.Size([2, 9, 84, 84])
    """
    if not isinstance(value, torch.Tensor):
        raise TypeError(f"{key!r}: expected a torch.Tensor, got {type(value).__name__}")
    if value.dtype != torch.uint8:
        raise TypeError(
            f"{key!r}: expected uint8 frames (values 0-255, as stored in the replay buffer), got dtype "
            f"{value.dtype}; augment the stored uint8 data before converting it to float"
        )
    if value.ndim < 3:
        raise ValueError(f"{key!r}: expected shape [*batch, C, H, W], got {tuple(value.shape)}")
    if value.shape[-3] % multiple_of:
        raise ValueError(
            f"{key!r}: expected a channel count that is a multiple of {multiple_of} (stacked RGB frames, "
            f"frame-major [r0, g0, b0, r1, ...]), got {value.shape[-3]} channels in shape {tuple(value.shape)}"
        )
    return value


def frames_in_out(owner: str, in_keys, out_keys) -> tuple[list[NestedKey], list[NestedKey]]:
    """One frames key in, one augmented key out, and not the same one (the clean frames are kept)."""
    in_keys = key_list(in_keys, [PIXELS], owner=owner, name="in_keys", names=("frames",))
    out_keys = key_list(out_keys, [PIXELS_AUG], owner=owner, name="out_keys", names=("augmented frames",))
    if out_keys == in_keys:
        raise ValueError(f"{owner}: out_keys {out_keys} must differ from in_keys {in_keys}: the clean frames are kept")
    return in_keys, out_keys


class SamplingTransform(Transform):
    """A torchrl ``Transform`` that only runs on replay-buffer samples (``forward``), never inside an env.

    Subclasses implement :meth:`_augment` (``tensordict -> tensordict``) and draw every random number through
    :meth:`_draw`, which uses this transform's own generator under a lock.

    Args:
        in_keys: keys read.
        out_keys: keys written.
        seed: seed of this transform's ``torch.Generator``; ``None`` draws a seed from ``torch``'s global
            generator (so ``torch.manual_seed`` still makes a run reproducible).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> class AddOne(SamplingTransform):
        ...     def _augment(self, td):
        ...         return td.set("y", td["x"] + 1)
        >>> t = AddOne(in_keys=["x"], out_keys=["y"], seed=0)
        >>> t(TensorDict(x=torch.zeros(2), batch_size=[2]))["y"].tolist()
        [1.0, 1.0]
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey],
        out_keys: Sequence[NestedKey],
        seed: int | None = None,
    ) -> None:
        super().__init__(in_keys=list(in_keys), out_keys=list(out_keys))
        self._lock = threading.Lock()
        self._generator = torch.Generator(device="cpu")
        self.set_seed(seed)

    # ----------------------------------------------------------------------------------------------- randomness
    @property
    def generator(self) -> torch.Generator:
        """This transform's own CPU ``torch.Generator`` (random draws are small and moved to the data's device)."""
        return self._generator

    def set_seed(self, seed: int | None = None) -> int:
        """Seeds this transform's generator; ``None`` draws a seed from ``torch``'s global generator.

        Returns:
            the seed used.
        """
        if seed is None:
            seed = int(torch.randint(0, 2**62, (1,)).item())
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise TypeError(f"seed must be an int or None, got {seed!r}")
        with self._lock:
            self._generator.manual_seed(seed)
        self._seed = seed
        return seed

    def _draw(self, fn: Callable[[torch.Generator], _T]) -> _T:
        """Runs ``fn(generator)`` under this transform's lock (prefetch threads share the transform)."""
        with self._lock:
            return fn(self._generator)

    # ---------------------------------------------------------------------------------------- buffer-side path
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        for key in self._required_keys():
            if key not in tensordict.keys(include_nested=True):
                raise KeyError(
                    f"{type(self).__name__}: key {key!r} not found in the sampled tensordict; "
                    f"its keys are {sorted(map(str, tensordict.keys(include_nested=True, leaves_only=True)))}"
                )
        return self._augment(tensordict)

    def _required_keys(self) -> list[NestedKey]:
        return list(self.in_keys)

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise NotImplementedError

    # ------------------------------------------------------------------------- env-side path: refuse clearly
    def _env_side_error(self) -> RuntimeError:
        return RuntimeError(
            f"{type(self).__name__} is a sampling-time transform: use it as a replay-buffer transform "
            f"(TensorDictReplayBuffer(..., transform=...)) or call it on a sampled batch, not inside a "
            f"TransformedEnv (it would augment the frames stored in the buffer instead of each sampled batch)"
        )

    def set_container(self, container: Any) -> None:
        from torchrl.envs import EnvBase

        if isinstance(container, EnvBase):
            raise self._env_side_error()
        super().set_container(container)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        raise self._env_side_error()

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        raise self._env_side_error()

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        raise self._env_side_error()

    def transform_output_spec(self, output_spec: Any) -> Any:
        raise self._env_side_error()

    def transform_input_spec(self, input_spec: Any) -> Any:
        raise self._env_side_error()

    def transform_observation_spec(self, observation_spec: Any) -> Any:
        raise self._env_side_error()

    # ------------------------------------------------------------------------------------------- module state
    def get_extra_state(self) -> dict:
        """The generator's state goes with the module's ``state_dict``, so a transform composed into a module
        (a view an agent computes in its update) resumes its random draws with that module's checkpoint."""
        with self._lock:
            return {"generator": self._generator.get_state()}

    def set_extra_state(self, state: dict) -> None:
        with self._lock:
            self._generator.set_state(state["generator"])

    # ------------------------------------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state = dict(state)
        state.pop("_lock", None)
        gen = state.pop("_generator", None)
        state["_generator_state"] = gen.get_state() if gen is not None else None
        return state

    def __setstate__(self, state: dict) -> None:
        gen_state = state.pop("_generator_state", None)
        super().__setstate__(state)
        self.__dict__["_lock"] = threading.Lock()
        gen = torch.Generator(device="cpu")
        if gen_state is not None:
            gen.set_state(gen_state)
        self.__dict__["_generator"] = gen
