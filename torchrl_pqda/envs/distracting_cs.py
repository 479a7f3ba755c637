"""DMC-GB's ``distracting_cs`` looks: the Distracting Control Suite (Stone et al., 2021) at DMC-GB's intensities.

Each intensity ``s`` (:data:`DCS_INTENSITIES`) perturbs three things at every episode's start, all static within
the episode (DMC-GB's ``dynamic=False``), as DMC-GB's ``src/env/distracting_control`` does:

- **camera**: the camera moves on a sphere around what it looks at, by up to ``pi / 2 * s`` horizontally,
  vertically and in roll, its distance scaled by ``[1 - 0.5 s, 1 + 1.5 s]``; kept in the upper quadrant except
  for reacher. A fixed camera keeps looking at its first look-at point, a tracking camera follows the agent.
- **colour**: every material's RGB drawn uniformly within ``+- s`` of its own (clipped to ``[0, 1]``).
- **background**: one still frame of a random clip among the first :data:`DCS_NUM_VIDEOS` ``[s]`` of the video
  folder (every clip from 0.3 on) replaces the skybox texture, and the floor turns translucent (alpha 0 for
  reacher, 1 for walker and cheetah, 0.3 otherwise).

Choices where DMC-GB leaves one open, and why: the colour draw is seeded by the env's seed (DCS's colour wrapper
draws from an unseeded generator, so its evaluations cannot be repeated); the frame is written on all six faces
of the skybox (DCS shrinks the texture to one face, which MuJoCo's renderer here does not take at run time); the
video folder is any folder of clips (DAVIS 2017's ``JPEGImages/480p`` frame folders in the original, walked in
name order; DMC-GB's list of DAVIS's validation videos is that order), and with no folder the held-out
photographs of the embedded default (:data:`~torchrl_pqda.media.SKIMAGE_TEST_PHOTOS`).
"""

from __future__ import annotations

import cv2
import numpy as np

from torchrl_pqda.envs.recolor import texture_view, upload_texture
from torchrl_pqda.media import VideoClips

__all__ = ["DCS_INTENSITIES", "DCS_MODES", "DCS_NUM_VIDEOS", "DistractingCS", "dcs_name"]

#: DMC-GB's intensities (``--distracting_cs_intensity``).
DCS_INTENSITIES = (0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
#: Clips a background is drawn from at each intensity (``None``: all of them), DMC-GB's ``DIFFICULTY_NUM_VIDEOS``.
DCS_NUM_VIDEOS = {0.025: 2, 0.05: 2, 0.1: 4, 0.15: 6, 0.2: 8, 0.3: None, 0.4: None, 0.5: None}
#: The floor's alpha per domain (DCS's ``ground_plane_alpha``).
GROUND_ALPHA = {"reacher": 0.0, "walker": 1.0, "cheetah": 1.0}
#: dm_control suite model names of the domains DCS supports.
DOMAINS = {"cart-pole": "cartpole", "planar walker": "walker", "cheetah": "cheetah",
           "two-link planar reacher": "reacher", "finger": "finger", "ball in cup": "ball_in_cup"}
SKY_FACE = 800  # texels per side of the skybox faces the frame is written to
FRAME_SIZE = (224, 224)  # clips are decoded at this size, then scaled to a skybox face


def dcs_name(intensity: float) -> str:
    """The look name of an intensity: ``dcs_name(0.1) == "distracting_cs_0.1"``."""
    return f"distracting_cs_{intensity:g}"


DCS_MODES: tuple[str, ...] = tuple(dcs_name(s) for s in DCS_INTENSITIES)


def _sphere(v: np.ndarray) -> np.ndarray:
    r = float(np.linalg.norm(v))
    return np.array([r, np.arctan2(v[1], v[0]), np.arctan2(np.linalg.norm(v[:2]), v[2])])


def _cartesian(r: float, h: float, v: float) -> np.ndarray:
    return np.array([r * np.sin(v) * np.cos(h), r * np.sin(v) * np.sin(h), r * np.cos(v)])


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation by ``angle`` about the unit vector ``axis``."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _look_at(target: np.ndarray, position: np.ndarray, upright: bool) -> np.ndarray:
    """The camera frame (MuJoCo's: it looks down its -z) that centres ``target``: with no roll (``upright``, DCS's
    upper-quadrant cameras), or the shortest rotation from looking straight down (reacher's, steady at the pole)."""
    d = target - position
    d = d / np.linalg.norm(d)
    if upright:
        yaw, pitch = np.arctan2(d[0], d[1]), np.arctan2(d[2], np.linalg.norm(d[:2])) + np.pi / 2
        return _rotation(np.array([0.0, 0.0, 1.0]), -yaw) @ _rotation(np.array([1.0, 0.0, 0.0]), pitch)
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(down, d)
    norm = np.linalg.norm(axis)
    if norm < 1e-9:
        return np.eye(3)
    return _rotation(axis / norm, np.arctan2(norm, float(np.dot(down, d))))


class DistractingCS:
    """One env's ``distracting_cs`` distraction (see the module; its look: :class:`~torchrl_pqda.envs.looks.DistractingCSLook`): colours and skybox at reset, the camera before
    every render (MuJoCo recomputes camera poses at each step).

    Args:
        intensity: one of :data:`DCS_INTENSITIES`.
        clips: the :class:`~torchrl_pqda.media.VideoClips` the backgrounds come from.
        seed: seeds every draw (camera, colours, background).

    Examples:
        >>> from torchrl_pqda.envs import make_env
        >>> env = make_env("cartpole-swingup", seed=0, render_quality="fast", look="distracting_cs_0.1")
        >>> env.rollout(2)["pixels"].shape
        torch.Size([2, 9, 84, 84])
    """

    def __init__(self, intensity: float, clips: VideoClips, seed: int = 0) -> None:
        if intensity not in DCS_NUM_VIDEOS:
            raise ValueError(f"distracting_cs intensity must be one of {DCS_INTENSITIES}, got {intensity!r}")
        self.intensity, self.clips, self.seed = intensity, clips, seed
        self.rng = np.random.RandomState(seed)
        n = DCS_NUM_VIDEOS[intensity]
        self.num_videos = clips.num_clips if n is None else min(n, clips.num_clips)
        self._original_rgb: np.ndarray | None = None
        self._physics_id: int | None = None
        self.camera: dict | None = None
        self.clip_index: int | None = None

    def reset(self, physics) -> None:
        domain = DOMAINS.get(physics.model.name)
        if domain is None:
            raise ValueError(f"distracting_cs supports the dm_control domains {sorted(DOMAINS.values())}, not the "
                             f"model {physics.model.name!r}")
        if self._physics_id != id(physics):  # first reset of this physics: its own colours
            self._original_rgb = physics.model.mat_rgba[:, :3].copy()
            self._physics_id = id(physics)
        s = self.intensity
        low = np.clip(self._original_rgb - s, 0.0, 1.0)
        high = np.clip(self._original_rgb + s, 0.0, 1.0)
        physics.model.mat_rgba[:, :3] = low + self.rng.uniform(size=low.shape) * (high - low)
        physics.named.model.mat_rgba["grid", "a"] = GROUND_ALPHA.get(domain, 0.3)
        self._set_background(physics)
        self._set_camera(physics, domain)

    def _set_background(self, physics) -> None:
        self.clip_index = int(self.rng.randint(self.num_videos))
        state = self.clips.start(self.clip_index, self.rng)
        t = int(self.rng.randint(self.clips.max_frames or 1))
        frame = self.clips.frame(self.clip_index, t, FRAME_SIZE, state)
        face = cv2.resize(frame, (SKY_FACE, SKY_FACE), interpolation=cv2.INTER_LINEAR)
        sky = texture_view(physics.model, "skybox")
        faces = sky.shape[0] // (SKY_FACE * SKY_FACE)
        sky[:] = np.tile(face.reshape(-1, 3), (faces, 1))[: sky.shape[0]]
        upload_texture(physics, "skybox")

    def _set_camera(self, physics, domain: str) -> None:
        s, cam = self.intensity, 0
        mode = int(physics.model.cam_mode[cam])  # 0: fixed, 2: trackcom
        if mode not in (0, 2):
            raise ValueError(f"distracting_cs moves fixed or trackcom cameras, camera {cam} has mode {mode}")
        pos = physics.named.data.cam_xpos[cam].copy()
        com = physics.named.data.subtree_com[1].copy()
        distance = np.linalg.norm(pos - com)
        lookat = physics.named.data.cam_xmat[cam].reshape(3, 3) @ np.array([0.0, 0.0, -distance]) + pos
        r0, h0, v0 = _sphere(pos - com if mode == 2 else pos)
        dh = dv = droll = np.pi / 2 * s
        h_lo, h_hi, v_lo, v_hi = h0 - dh, h0 + dh, v0 - dv, v0 + dv
        upright = domain != "reacher"
        if upright:  # DCS keeps the camera in the upper quadrant
            v_lo, v_hi, h_lo, h_hi = max(v_lo, 0.0), min(v_hi, np.pi / 2), max(h_lo, -np.pi), min(h_hi, 0.0)
        r = self.rng.uniform(max(r0 * (1 - 0.5 * s), 0.0), r0 * (1 + 1.5 * s))
        self.camera = {"mode": mode, "lookat": lookat, "upright": upright, "roll": self.rng.uniform(-droll, droll),
                       "offset": _cartesian(r, self.rng.uniform(h_lo, h_hi), self.rng.uniform(v_lo, v_hi))}
        self.before_render(physics)

    def before_render(self, physics) -> None:
        """Puts the episode's camera pose into the physics' data, where MuJoCo's renderer reads it."""
        c, cam = self.camera, 0
        if c is None:
            return
        if c["mode"] == 2:  # trackcom: around the agent's centre of mass, looking where the camera looks now
            com = physics.named.data.subtree_com[1]
            pos = c["offset"] + com
            now = physics.named.data.cam_xpos[cam]
            dist = np.linalg.norm(now - com)
            target = physics.named.data.cam_xmat[cam].reshape(3, 3) @ np.array([0.0, 0.0, -dist]) + now
        else:
            pos, target = c["offset"], c["lookat"]
        xmat = _look_at(target, pos, c["upright"]) @ _rotation(np.array([0.0, 0.0, 1.0]), c["roll"])
        physics.named.data.cam_xpos[cam] = pos
        physics.named.data.cam_xmat[cam] = xmat.reshape(-1)

    def apply(self, frame: np.ndarray, physics) -> np.ndarray:
        return frame

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(intensity={self.intensity}, seed={self.seed}, "
                f"videos={self.num_videos} of {self.clips.kind}:{self.clips.num_clips})")
