"""Shared test setup: headless rendering and quiet TorchRL warnings before anything imports dm_control."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("RL_WARNINGS", "False")
