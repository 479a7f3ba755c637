"""Environments: pixel dm_control tasks (the suite's and our robot arm's) as TorchRL envs, and their looks.

- :func:`make_env` (:mod:`~torchrl_pqda.envs.dmc`): the env factory; :data:`TASKS` (:mod:`~.tasks`) its tasks.
- :data:`LOOKS`, :func:`get_look` (:mod:`~.looks`): one registry of looks (``train``, DMControl-GB's modes, the
  CVDMC grid, the robot test looks) and the mode grammar; :func:`register_look`, :func:`load_look_modules`
  (:mod:`~.look_plugins`): looks of your own, one file each.
- :mod:`~.distraction` (per-env orchestration), :mod:`~.recolor` (MuJoCo model recolouring),
  :mod:`~.color_sets` (DMC-GB's colour draws), :mod:`~.chroma_key` (DMC-GB's green screen),
  :mod:`~.robot` (the robot tasks' model and rewards).
"""

from torchrl_pqda.envs.dmc import make_dmc_base_env, make_env, pixel_physics
from torchrl_pqda.envs.look_plugins import load_look_modules, register_look
from torchrl_pqda.envs.looks import LOOKS, Look, get_look
from torchrl_pqda.envs.tasks import TASKS

__all__ = ["LOOKS", "TASKS", "Look", "get_look", "load_look_modules", "make_dmc_base_env", "make_env", "pixel_physics",
           "register_look"]
