"""The tensordict keys the package's parts agree on: one place for what the buffer stores and the agent encodes.

Every component takes its keys as arguments (TorchRL's ``in_keys`` / ``out_keys``), so none of them *needs*
these names; they are the defaults, and the recipe's wiring (the stored keys, the agent's views) reads them
from here so that a rename happens in one line.

Examples:
    >>> from torchrl_pqda import keys
    >>> keys.VIEWS[keys.PIXELS_AUG]
    'feature_aug'
    >>> ("next", keys.MASK) in keys.STORED_KEYS
    True
"""

from __future__ import annotations

from tensordict.utils import NestedKey

#: uint8 frame stack ``[*B, 3k, H, W]`` the env writes (frame-major RGB).
PIXELS: str = "pixels"
#: uint8 foreground mask ``[*B, k, H, W]`` the collection-time mask transform writes, one channel per frame.
MASK: str = "mask"
#: the augmented view a sampling-time augmentation writes beside the clean frames.
PIXELS_AUG: str = "pixels_aug"
#: SGQN and SMG: the overlay-augmented frames their auxiliary views read (written at sampling).
PIXELS_OVERLAY: str = "pixels_overlay"
#: SGQN: the critic's attribution mask of the frames, ``[*B, k, H, W]`` like ``MASK`` (written in the update).
ATTRIBUTION_MASK: str = "attribution_mask"
#: SGQN: the frames with their non-salient pixels filled, the view of its Q-consistency (written in the update).
PIXELS_MASKED: str = "pixels_masked"
#: SMG: its learned foreground mask, float ``[*B, k, H, W]`` in ``[0, 1]`` (written in the update).
SMG_MASK: str = "smg_mask"
#: SMG: the attribution-augmented frames, masked foreground over a natural image (written in the update).
PIXELS_ATTRIB: str = "pixels_attrib"
#: SMG: that natural image, uint8 ``[*B, 3k, H, W]``, the target of its background model (written in the update).
SMG_BACKGROUND: str = "smg_background"
#: SMG: the view of its Q- and foreground consistency, attribution or overlay (written in the update).
PIXELS_SMG: str = "pixels_smg"
#: the encoder's features of the clean view, read by the actor and the Q heads.
FEATURE: str = "feature"
#: the encoder's features of the augmented view, read by the consistency terms.
FEATURE_AUG: str = "feature_aug"
#: the action (TorchRL's default key).
ACTION: str = "action"

#: sub-tensordict of what the actor reads, per feature key: the critic's features, or the conv trunk's output when
#: the actor has its own projection (DMControl-GB); ``("next", ACTOR_INPUT, FEATURE)`` picks the TD target's action.
ACTOR_INPUT: str = "actor_input"

#: the collector's trajectory id of a step (TorchRL's ``("collector", "traj_ids")``): unique across a multi-process
#: collector's workers, so stored steps can be told apart by trajectory (frames-once storage rebuilds stacks per one).
TRAJ_ID: NestedKey = ("collector", "traj_ids")

#: frame key -> feature key: which view the agent's encoder reads and where it writes its features.
VIEWS: dict[NestedKey, NestedKey] = {PIXELS: FEATURE, PIXELS_AUG: FEATURE_AUG}

#: What an update reads (frames and masks at s and s', the action and the transition's outcome) and the
#: trajectory id of the step.
STORED_KEYS: tuple[NestedKey, ...] = (
    PIXELS,
    MASK,
    ACTION,
    ("next", PIXELS),
    ("next", MASK),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
    TRAJ_ID,
)
