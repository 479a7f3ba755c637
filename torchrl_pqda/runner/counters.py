"""The training loop's counters, typed: what a run has done, saved in its checkpoint and restored on resume."""

from __future__ import annotations

import dataclasses
import math

__all__ = ["RunCounters"]


@dataclasses.dataclass
class RunCounters:
    """Where a run stands. A checkpoint stores :meth:`state_dict`; :meth:`from_state` reads it back.

    Examples:
        >>> c = RunCounters()
        >>> c.frames += 8000
        >>> c.eval_due(every_frames=4000, total_frames=100_000)
        True
        >>> c.evaluated = 8000
        >>> c.eval_due(every_frames=4000, total_frames=100_000)
        False
        >>> RunCounters.from_state({"frames": 8, "updates": 1}).evaluated  # saved before ``evaluated`` existed
        8
    """

    frames: int = 0  #: env frames collected (agent steps x action repeat)
    updates: int = 0  #: gradient updates done
    evaluated: int = 0  #: frames of the last finished evaluation (a frame's checkpoint is saved before its eval)
    trajectories: int = 0  #: trajectory ids handed out (a resumed collector numbers its own from 0)
    last_eval: float = math.nan  #: the train look's return at the last evaluation (NaN before the first)

    def eval_due(self, every_frames: int, total_frames: int) -> bool:
        """Whether an evaluation boundary passed since the last evaluation, or the budget ended without one."""
        crossed = self.frames // every_frames > self.evaluated // every_frames
        return crossed or (self.frames >= total_frames and self.evaluated < self.frames)

    def state_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_state(cls, state: dict) -> RunCounters:
        """Counters from a checkpoint's dict; checkpoints saved before a field existed get its old meaning."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(state) - names)
        if unknown:
            raise ValueError(f"checkpoint counters {unknown} are not RunCounters fields {sorted(names)}.")
        state = {"evaluated": state.get("frames", 0), **state}
        return cls(**state)
