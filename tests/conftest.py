"""Shared test setup: headless rendering and quiet TorchRL warnings before anything imports dm_control."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("RL_WARNINGS", "False")

import numpy as np
import pytest
import torch


@pytest.fixture(autouse=True)
def _seed_global_rngs():
    """Every test starts from the same global RNG state, whatever ran before it (sampling, init, ...)."""
    torch.manual_seed(0)
    np.random.seed(0)
