"""Foreground masks: GMMMaskTransform (eq. 1-2), GTMaskTransform, masks cached in the replay buffer."""

from __future__ import annotations

import functools
import pickle

import numpy as np
import pytest
import torch
from tensordict import MemoryMappedTensor, TensorDict
from torchrl.collectors import Collector
from torchrl.data import Bounded, Composite, LazyMemmapStorage, TensorDictReplayBuffer, Unbounded
from torchrl.envs import CatFrames, Compose, EnvBase, ParallelEnv, PermuteTransform, SerialEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_pqda.envs.dmc import make_env, pixel_physics
from torchrl_pqda.transforms.gmm_mask import GMMMaskTransform
from torchrl_pqda.transforms.gt_mask import GTMaskTransform, segmentation_mask
from torchrl_pqda.transforms.mask_models import ColourChangeModel
from torchrl_pqda.transforms.mask_models.colour_change import fill_holes

H = W = 48
SIDE = 8
# The square visits the 36 cells of a 6x6 grid in a fixed shuffled order, so a pixel is covered at most one
# frame in 36: an object that stays put long enough becomes background in any online model (eq. 2).
CELLS = np.random.default_rng(1).permutation(36)


class MovingSquareEnv(EnvBase):
    """A uint8 image env without dm_control: a bright square sliding over a fixed textured background.

    ``layout="chw"`` emits ``[3, H, W]`` (what GMMMaskTransform expects), ``"hwc"`` emits ``[H, W, 3]``,
    ``dtype=torch.float32`` emits floats in ``[0, 1]`` (both for the error tests).
    """

    def __init__(self, layout: str = "chw", dtype: torch.dtype = torch.uint8, episode_len: int = 40, start: int = 0):
        super().__init__(batch_size=[])
        self.layout, self.img_dtype, self.episode_len, self.start = layout, dtype, episode_len, start
        rng = np.random.default_rng(0)
        # Fixed texture: 4x4-pixel tiles of random dark blues and greys (like dm_control's floor and sky); the
        # object is orange, a colour the background never shows (what method="colour" relies on).
        lo, hi = np.array([0, 20, 60]), np.array([60, 100, 160])
        tiles = rng.integers(lo, hi, size=(H // 4, W // 4, 3)).astype(np.uint8)
        self.background = torch.from_numpy(np.kron(tiles, np.ones((4, 4, 1), dtype=np.uint8)))  # [H, W, 3]
        shape = (3, H, W) if layout == "chw" else (H, W, 3)
        if dtype == torch.uint8:
            pix = Bounded(0, 255, shape=shape, dtype=torch.uint8)
        else:
            pix = Bounded(0.0, 1.0, shape=shape, dtype=dtype)
        self.observation_spec = Composite(pixels=pix, position=Unbounded(shape=(2,), dtype=torch.int64))
        self.action_spec = Bounded(-1.0, 1.0, shape=(1,))
        self.reward_spec = Unbounded(shape=(1,))
        self.t = 0

    def position(self, t: int) -> tuple[int, int]:
        """Top-left corner of the square at step ``t`` of an episode (a diagonal bounce)."""
        cell = int(CELLS[(self.start + t) % len(CELLS)])
        return (cell // 6) * SIDE, (cell % 6) * SIDE

    def truth(self, t: int) -> torch.Tensor:
        """The object's true ``[H, W]`` mask at step ``t``."""
        y, x = self.position(t)
        m = torch.zeros(H, W, dtype=torch.uint8)
        m[y : y + SIDE, x : x + SIDE] = 1
        return m

    def _obs(self) -> TensorDict:
        img = self.background.clone()
        img[self.truth(self.t).bool()] = torch.tensor([250, 200, 60], dtype=torch.uint8)
        if self.layout == "chw":
            img = img.permute(2, 0, 1).contiguous()
        if self.img_dtype != torch.uint8:
            img = img.to(self.img_dtype) / 255
        return TensorDict(pixels=img, position=torch.tensor(self.position(self.t)), batch_size=[])

    def _reset(self, tensordict):
        self.t = 0
        return self._obs()

    def _step(self, tensordict):
        self.t += 1
        out = self._obs()
        out["reward"] = torch.zeros(1)
        out["done"] = torch.tensor([self.t >= self.episode_len])
        out["terminated"] = out["done"].clone()
        return out

    def _set_seed(self, seed):
        return seed


class ReplacedTargetEnv(MovingSquareEnv):
    """The moving square plus a red target square re-placed at each reset and still within an episode.

    Like the robot tasks' reach target and box: the motion within an episode never reveals it.
    """

    TARGET = 6

    def __init__(self, episode_len: int = 15, seed: int = 0):
        super().__init__(episode_len=episode_len)
        self.rng = np.random.default_rng(seed)
        self.target_at = (0, 0)

    def target_truth(self) -> torch.Tensor:
        """The target's visible ``[H, W]`` mask (the moving square is drawn over it)."""
        y, x = self.target_at
        m = torch.zeros(H, W, dtype=torch.uint8)
        m[y : y + self.TARGET, x : x + self.TARGET] = 1
        return m & (1 - self.truth(self.t))

    def _obs(self) -> TensorDict:
        out = super()._obs()
        out["pixels"][:, self.target_truth().bool()] = torch.tensor([220, 30, 30], dtype=torch.uint8)[:, None]
        return out

    def _reset(self, tensordict):
        self.target_at = tuple(int(v) for v in self.rng.integers(0, H - self.TARGET, size=2))
        return super()._reset(tensordict)


def masked(env=None, **kwargs) -> TransformedEnv:
    return TransformedEnv(env if env is not None else MovingSquareEnv(), GMMMaskTransform(**kwargs))


def iou(a: torch.Tensor, b: torch.Tensor) -> float:
    a, b = a.bool(), b.bool()
    return (a & b).sum().item() / max((a | b).sum().item(), 1)


# -- GMMMaskTransform on the mock env --------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["colour_change", "colour", "mog2"])
def test_mask_covers_moving_object_after_warmup(method):
    env = masked(method=method, warmup_frames=5)
    td = env.rollout(30)
    masks = td["next", "mask"]
    assert masks.shape == (30, 1, H, W) and masks.dtype == torch.uint8
    assert set(masks.unique().tolist()) <= {0, 1}
    base = env.base_env
    scores = [iou(masks[t, 0], base.truth(t + 1)) for t in range(10, 30)]
    assert min(scores) > 0.8, scores
    # During warm-up the default mask is all foreground (augmentation then keeps the frame whole).
    assert td["mask"][0].all() and td["next", "mask"][:4].all()


def test_spec_and_check_env_specs_single_env():
    env = masked()
    spec = env.observation_spec["mask"]
    assert spec.shape == (1, H, W) and spec.dtype == torch.uint8
    assert spec.space.low.max() == 0 and spec.space.high.min() == 1
    check_env_specs(env)


def test_in_compose_with_catframes_stacks_masks():
    env = TransformedEnv(
        MovingSquareEnv(),
        Compose(GMMMaskTransform(warmup_frames=0), CatFrames(N=3, dim=-3, in_keys=["pixels", "mask"])),
    )
    check_env_specs(env)
    td = env.rollout(5)
    assert td["pixels"].shape == (5, 9, H, W) and td["next", "mask"].shape == (5, 3, H, W)
    assert env.observation_spec["mask"].shape == (3, H, W)


def test_episode_boundary_keep_vs_fresh():
    for on_reset, seen_after in (("keep", 12), ("fresh", 1)):
        env = masked(on_reset=on_reset, warmup_frames=3)
        env.rollout(10)  # reset + 10 steps = 11 frames
        td = env.reset()
        t = env.transform
        assert t._seen == [seen_after], on_reset
        model = t._models[0]
        env.rollout(2, auto_reset=False, tensordict=td)
        assert t._models[0] is model  # a step never swaps the model


def test_fresh_model_rewarms_at_episode_boundary():
    env = masked(on_reset="fresh", warmup_frames=4)
    env.rollout(10)
    assert env.reset()["mask"].all()  # warm-up again after a boundary
    kept = masked(on_reset="keep", warmup_frames=4)
    kept.rollout(10)
    assert not kept.reset()["mask"].all()


def test_batched_env_partial_reset_outside_workers():
    env = masked(SerialEnv(2, MovingSquareEnv), on_reset="fresh", warmup_frames=0)
    check_env_specs(env)
    env.rollout(6)
    t = env.transform
    assert t._seen == [7, 7]
    before = t._last_mask.clone()
    model_1 = t._models[1]
    td = env.reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2]))
    assert t._seen == [1, 7]  # row 0: fresh model fed its reset frame; row 1 not fed again
    assert t._models[1] is model_1
    assert td["mask"].shape == (2, 1, H, W)
    assert torch.equal(t._last_mask[1], before[1])


@pytest.mark.slow
def test_parallel_env_inside_and_outside_workers():
    # Inside: each worker's square starts elsewhere, so a model shared between workers would mix the two.
    # Outside: one transform on the batched env keeps one model per worker row. One ParallelEnv for both (cost).
    starts = [0, 7]
    workers = [functools.partial(masked, MovingSquareEnv(start=s), warmup_frames=0) for s in starts]
    env = TransformedEnv(ParallelEnv(2, workers), GMMMaskTransform(out_keys=["mask_outside"], warmup_frames=0))
    try:
        check_env_specs(env)
        td = env.rollout(15)
        assert td["next", "mask"].shape == td["next", "mask_outside"].shape == (2, 15, 1, H, W)
        assert len(env.transform._models) == 2
        for w, s in enumerate(starts):
            truth = MovingSquareEnv(start=s).truth(15)
            assert iou(td["next", "mask"][w, -1, 0], truth) > 0.8
            assert iou(td["next", "mask_outside"][w, -1, 0], truth) > 0.8
    finally:
        env.close()


def test_clone_and_pickle_give_fresh_models():
    t = GMMMaskTransform(warmup_frames=0)
    frame = torch.zeros(3, H, W, dtype=torch.uint8)
    for _ in range(3):
        t(TensorDict(pixels=frame, batch_size=[]))
    assert len(t._models) == 1
    c = t.clone()
    assert c._models == [] and c._seen == [] and c._last_mask is None
    u = pickle.loads(pickle.dumps(t))
    assert u._models == [] and u.mog2_params == t.mog2_params
    c(TensorDict(pixels=frame, batch_size=[]))
    u(TensorDict(pixels=frame, batch_size=[]))
    assert t._seen == [3] and c._seen == [1] and u._seen == [1]  # copies never touch the original's model
    assert c._models[0] is not t._models[0]


def test_no_env_batched_call_one_model_per_row():
    t = GMMMaskTransform(warmup_frames=0)
    envs = [MovingSquareEnv(start=0), MovingSquareEnv(start=7)]
    for step in range(12):
        for e in envs:
            e.t = step
        pix = torch.stack([e._obs()["pixels"] for e in envs])
        out = t(TensorDict(pixels=pix, batch_size=[2]))
    assert len(t._models) == 2 and out["mask"].shape == (2, 1, H, W)
    assert iou(out["mask"][0, 0], envs[0].truth(11)) > 0.8 and iou(out["mask"][1, 0], envs[1].truth(11)) > 0.8


def test_colour_change_finds_target_replaced_each_episode():
    # Learnt across episodes: the target moves only between episodes, yet after a few its colour is foreground.
    env = masked(ReplacedTargetEnv(), warmup_frames=0)  # the default method, colour_change
    td = env.rollout(15)
    assert (td["next", "mask"][-1, 0] & env.base_env.target_truth()).sum() == 0  # not in the first episode
    for _ in range(3):
        env.rollout(15)
    td = env.rollout(15)
    base = env.base_env
    target = base.target_truth()
    masks = td["next", "mask"][:, 0]
    assert target.sum() > 0
    covered = [(m & target).sum().item() / target.sum().item() for m in masks]
    assert min(covered) > 0.9, covered
    # ... the moving square is still covered, and little else is (a few pixels where the old target was)
    for t, m in enumerate(masks):
        square, wanted = base.truth(t + 1), base.truth(t + 1) | target
        assert (m & square).sum() == square.sum(), t
        assert m.sum() < 1.5 * wanted.sum(), t


def test_colour_change_marks_nothing_once_the_mover_leaves():
    # The cart driven out of view: Otsu alone splits the background in two; min_rate keeps the mask empty.
    background = np.zeros((32, 32, 3), np.uint8)
    background[..., 2] = 120
    background[20:, :, 1] = 60  # a floor, another colour, that the square never crosses
    kwargs = {"mean_frames": 0, "step": 255}  # the background follows each frame: change = this frame's motion
    model, old = ColourChangeModel(**kwargs), ColourChangeModel(min_rate=0.0, **kwargs)
    for t in range(40):
        frame = background.copy()
        if t < 30:
            x = 3 * t % 24
            frame[10:18, x : x + 8] = (230, 150, 60)
        mask, old_mask = model.apply(frame), old.apply(frame)
    assert mask.sum() == 0 and old_mask[:20].all()


def test_colour_change_keeps_a_slow_body_with_a_fast_tip():
    # Finger-spin's first episode: the body's colour changes in ~1/5 of its appearances, a small tip's in all.
    # On the rates themselves Otsu splits the tip from the rest and drops the body; rate_power 0.8 keeps it.
    rng = np.random.default_rng(0)
    kwargs = {"mean_frames": 0, "step": 255}  # the background follows each frame: change = this frame's motion
    model, linear = ColourChangeModel(**kwargs), ColourChangeModel(rate_power=1.0, **kwargs)
    for t in range(80):
        frame = np.zeros((84, 84, 3), np.uint8)
        frame[..., 2] = 110
        x = 10 + 4 * (t % 8)  # a 10x35 body sliding right by 4 px a frame, then back
        frame[20:30, x : x + 35] = (200, 140, 80)
        y, z = rng.integers(40, 78, size=2)
        frame[y : y + 6, z : z + 6] = (240, 70, 30)  # a 6x6 tip jumping anywhere
        mask, linear_mask = model.apply(frame), linear.apply(frame)
    body = np.zeros((84, 84), bool)
    body[20:30, x : x + 35] = True
    assert mask[body].all() and mask.sum() == 350 + 36
    assert not linear_mask[body].any() and linear_mask.sum() == 36


def test_colour_change_cold_start_marks_what_has_not_moved_yet():
    # One physics step per frame: the cart stands still for its first frames. Before any change is counted the
    # mask is what is off the border's colours; from the first frame with motion the learnt rates take over, with
    # the border contrast beside them for the first mean_frames frames (the background is still learning).
    background = np.zeros((32, 32, 3), np.uint8)
    background[..., 2] = 120
    background[24:, :, 1] = 60  # a floor, touching the border
    background[3:7, 24:28] = (40, 200, 40)  # a still part of the scene, off the border
    cart = np.zeros((32, 32), bool)
    cart[10:18, 8:16] = True
    still = background.copy()
    still[cart] = (230, 150, 60)
    model, empty = ColourChangeModel(mean_frames=8), ColourChangeModel(cold_border=0)
    for _ in range(5):
        mask = model.apply(still)
        assert mask[cart].all() and mask[3:7, 24:28].all() and mask.sum() == 64 + 16
        assert empty.apply(still).sum() == 0
    moved = background.copy()
    moved[10:18, 12:20] = (230, 150, 60)
    for frame in (moved, still, moved):  # frames 6-8: the cart moves, the still part is kept
        mask = model.apply(frame)
        assert mask[3:7, 24:28].all() and mask.sum() == 64 + 16
    mask = model.apply(still)  # frame 9: the rates alone
    assert mask[cart].all() and mask[3:7, 24:28].sum() == 0  # never changed: not foreground any more


def test_colour_change_cold_start_is_off_on_a_textured_background():
    # The mock's random tiles: a quarter of the frame shows colours its border does not. The border contrast then
    # marks nothing, in the cold start and beside the rates in the first mean_frames (20) frames, where without
    # the area cap it would mark the texture.
    env = MovingSquareEnv()
    frames = np.ascontiguousarray(env.rollout(20)["pixels"].permute(0, 2, 3, 1).numpy())
    model, uncapped = ColourChangeModel(), ColourChangeModel(cold_area=1.0)
    for t, frame in enumerate(frames):
        mask, wide = model.apply(frame), uncapped.apply(frame)
        assert wide.sum() > 0.2 * H * W
        if t == 0:
            assert mask.sum() == 0
        elif t >= 8:  # once the first positions' ghosts have left the background's mean: the square, exactly
            assert (mask == env.truth(t).numpy()).all()


# -- errors ----------------------------------------------------------------------------------------------------


def test_float_pixels_raise():
    with pytest.raises(TypeError, match="uint8 pixels.*float32"):
        _ = masked(MovingSquareEnv(dtype=torch.float32)).observation_spec
    with pytest.raises(TypeError, match="float32"):
        GMMMaskTransform()(TensorDict(pixels=torch.zeros(3, H, W), batch_size=[]))


def test_hwc_pixels_raise():
    with pytest.raises(ValueError, match=r"CHW.*\(48, 48, 3\).*HWC"):
        _ = masked(MovingSquareEnv(layout="hwc")).observation_spec
    with pytest.raises(ValueError, match="HWC"):
        GMMMaskTransform()(TensorDict(pixels=torch.zeros(H, W, 3, dtype=torch.uint8), batch_size=[]))
    # and with the permute first it works
    env = TransformedEnv(
        MovingSquareEnv(layout="hwc"), Compose(PermuteTransform((-1, -3, -2), in_keys=["pixels"]), GMMMaskTransform())
    )
    check_env_specs(env)


def test_wrong_key_raises():
    with pytest.raises(KeyError, match="'image'.*pixels"):
        _ = masked(in_keys=["image"]).observation_spec
    with pytest.raises(KeyError, match="'image'"):
        GMMMaskTransform(in_keys=["image"])(TensorDict(pixels=torch.zeros(3, H, W, dtype=torch.uint8), batch_size=[]))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"history": 0}, "history"),
        ({"var_threshold": 0.0}, "var_threshold"),
        ({"n_mixtures": 0}, "n_mixtures"),
        ({"learning_rate": 2.0}, "learning_rate"),
        ({"shadows": "grey"}, "shadows"),
        ({"warmup_frames": -1}, "warmup_frames"),
        ({"on_reset": "sometimes"}, "on_reset"),
        ({"method": "knn"}, "method"),
        ({"colour_ratio": 0.0}, "colour_ratio"),
        ({"change_threshold": 300}, "change_threshold"),
        ({"in_keys": ["a", "b"]}, "one pixel key"),
    ],
)
def test_construction_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GMMMaskTransform(**kwargs)


# -- masks in the replay buffer ----------------------------------------------------------------------------------


def test_masks_cached_in_replay_buffer(tmp_path):
    def make():
        return TransformedEnv(
            MovingSquareEnv(episode_len=25),
            # the colour models need a few frames of motion before their masks are meaningful: warm up past them
            Compose(GMMMaskTransform(warmup_frames=8), CatFrames(N=3, dim=-3, in_keys=["pixels", "mask"])),
        )

    collector = Collector(make, frames_per_batch=60, total_frames=60)
    data = next(iter(collector))
    collector.shutdown()
    assert data["mask"].dtype == torch.uint8 and data["next", "mask"].shape == (60, 3, H, W)
    rb = TensorDictReplayBuffer(storage=LazyMemmapStorage(100, scratch_dir=tmp_path), batch_size=16)
    rb.extend(data.exclude("collector"))
    stored = rb.storage[:60]
    assert stored["mask"].dtype == torch.uint8 and stored["next", "mask"].dtype == torch.uint8
    assert isinstance(rb.storage._storage["next", "mask"], MemoryMappedTensor)  # on disk, not recomputed
    sample = rb.sample()
    idx = sample["index"]
    assert torch.equal(sample["mask"], data["mask"][idx])
    assert torch.equal(sample["next", "mask"], data["next", "mask"][idx])
    assert torch.equal(sample["next", "pixels"], data["next", "pixels"][idx])
    # Every stored newest-frame mask past the warm-up is the object seen in that very frame. Warm-up masks are all
    # ones (the default warmup_mask) and only the stream's first frames are warm-up (on_reset="keep"): the
    # check must cover almost every stored step, so it cannot pass by skipping them all.
    checked = 0
    for t in range(60):
        y, x = data["next", "position"][t].tolist()
        truth = torch.zeros(H, W, dtype=torch.uint8)
        truth[y : y + SIDE, x : x + SIDE] = 1
        m = stored["next", "mask"][t, -1]
        if not m.all():
            assert iou(m, truth) > 0.7, t
            checked += 1
    assert checked >= 60 - 8, checked


@pytest.mark.parametrize("method", ["colour_change", "colour"])
def test_colour_methods_need_rgb(method):
    with pytest.raises(ValueError, match="RGB.*mog2"):
        GMMMaskTransform(method=method)(TensorDict(pixels=torch.zeros(1, H, W, dtype=torch.uint8), batch_size=[]))


@pytest.mark.parametrize(
    "kwargs, match",
    [({"change_threshold": 0}, "change_threshold"), ({"levels": 0}, "levels"), ({"step": 0}, "step"),
     ({"mean_frames": -1}, "mean_frames"), ({"max_hole": 1.5}, "shares"), ({"min_rate": 1.0}, "min_rate"),
     ({"rate_power": 0}, "rate_power"), ({"rate_power": 2}, "rate_power"), ({"cold_border": -1}, "cold_border"),
     ({"cold_area": 0}, "cold_area")],
)
def test_colour_change_model_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ColourChangeModel(**kwargs)


def test_fill_holes_fills_small_enclosed_holes_only():
    mask = np.zeros((20, 20), np.uint8)
    mask[1:19, 1:19] = 1
    mask[3:5, 3:5] = 0  # a 4-pixel hole
    mask[8:16, 8:16] = 0  # a 64-pixel hole
    mask[0:1, 10:12] = 0  # background on the border: not a hole
    mask[1:3, 10:12] = 0  # ... nor what touches it
    filled = fill_holes(mask, max_area=10)  # the holes together exceed max_area: each is judged alone
    assert filled[3:5, 3:5].all() and not filled[8:16, 8:16].any() and not filled[0:3, 10:12].any()
    assert (filled >= mask).all() and int(filled.sum()) == int(mask.sum()) + 4
    assert int(fill_holes(mask, max_area=100).sum()) == int(mask.sum()) + 4 + 64


def test_mog2_takes_greyscale():
    out = GMMMaskTransform(method="mog2")(TensorDict(pixels=torch.zeros(1, H, W, dtype=torch.uint8), batch_size=[]))
    assert out["mask"].shape == (1, H, W)


# -- dm_control: ground truth, and the GMM mask inside make_env's ParallelEnv workers ----------------------------


def test_gt_mask_matches_segmentation_and_specs():
    env = make_env("cartpole-swingup", render_quality="fast", frame_stack=2, mask=GTMaskTransform())
    check_env_specs(env)
    td = env.rollout(2)
    assert td["mask"].shape == (2, 2, 84, 84) and td["mask"].dtype == torch.uint8
    physics = pixel_physics(env)
    expected = segmentation_mask(physics, 84, 84, camera_id=0)
    assert torch.equal(td["next", "mask"][-1, -1], torch.from_numpy(expected))
    assert 0 < expected.sum() < 0.2 * 84 * 84  # the cart and pole, not the floor, rails or skybox


def test_gt_mask_outside_dm_control_raises():
    with pytest.raises(RuntimeError, match="MuJoCo physics"):
        TransformedEnv(MovingSquareEnv(), GTMaskTransform()).rollout(1)


@pytest.mark.slow
def test_gmm_mask_in_make_env_parallel_workers():
    env = make_env(
        "cartpole-swingup", render_quality="fast", frame_stack=3, num_envs=2,
        mask=lambda: GMMMaskTransform(warmup_frames=1),
    )
    try:
        check_env_specs(env)
        td = env.rollout(3)
        assert td["next", "mask"].shape == (2, 3, 3, 84, 84) and td["next", "mask"].dtype == torch.uint8
        assert env.observation_spec["mask"].shape == (2, 3, 84, 84)
    finally:
        env.close()


def test_default_mask_overlaps_mujocos_segmentation_on_real_frames():
    """The recipe's default mask (``GMMMaskTransform()``: colour_change) on rendered cartpole frames, random
    actions, against MuJoCo's segmentation: IoU above 0.6 over the last frames (the mask bench reads about 0.9
    on this task, results/masks/). Fails on a mask that does not follow the agent (made as a bug in a copy: the
    mask of the first step kept for every frame; this test failed at IoU 0.005)."""
    from torchrl_pqda.evaluation.mask_quality import REFERENCE_KEY, mask_iou, with_reference_mask

    env = with_reference_mask(make_env("cartpole-swingup", seed=3, render_quality="fast", frame_stack=1,
                                       mask=GMMMaskTransform()))
    torch.manual_seed(0)
    td = env.rollout(40)
    mask, truth = td["next", "mask"][20:, -1], td["next", REFERENCE_KEY][20:, -1]
    assert truth.float().mean() > 0.005  # the agent is in view
    assert float(mask_iou(mask, truth).mean()) > 0.6
