"""Environment factories: pixel DMControl (and, later, the distraction benchmarks)."""

from torchrl_pqda.envs.dmc import TASKS, make_env, make_dmc_base_env, pixel_physics

__all__ = ["TASKS", "make_env", "make_dmc_base_env", "pixel_physics"]
