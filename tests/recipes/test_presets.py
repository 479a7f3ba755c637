"""Every preset of the README's table builds the mask, augmentations and consistency term the table names.

The expectations are written here, from the README's preset table, not read from the presets: a preset wired to
another mask, augmentation or term fails (made as a bug in a copy: ``svea.yaml`` with ``augment: fbda`` and
``consistency: paqc``; this test failed on both).
"""

import re
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import _flatten
from torchrl_pqda.runner.factories import make_mask_factory, make_sampling_transforms

ROOT = Path(__file__).resolve().parents[2]
MISSING = object()
NEXT = "('next', 'pixels')"
SHIFT = ("RandomShift", ["pixels"], ["pixels"])
SHIFT_MASK = ("RandomShift", ["pixels", "mask"], ["pixels", "mask"])
SHIFT_NEXT = ("RandomShift", [NEXT], [NEXT])
GMM = "GMMMaskTransform:colour_change"
FBDA = ("FBDATransform", ["pixels", "mask"], ["pixels_aug"])
OVERLAY = ("RandomOverlay", ["pixels"], ["pixels_aug"])
OVERLAY_SIDE = ("RandomOverlay", ["pixels"], ["pixels_overlay"])  # SGQN's and SMG's overlay, beside their views

#: preset -> (mask at collection, sampling transforms in order, consistency term, method composed in)
TABLE = {
    "pqda": (GMM, [SHIFT_MASK, SHIFT_NEXT, FBDA], "paqc", "none"),
    "pqda_paper": (GMM, [SHIFT_MASK, SHIFT_NEXT, FBDA], "paqc", "none"),
    "sac": (None, [], "none", "none"),
    "drq": (None, [SHIFT, SHIFT_NEXT], "none", "none"),
    "svea": (None, [SHIFT, SHIFT_NEXT, OVERLAY], "svea", "none"),
    "svea_conv": (None, [SHIFT, SHIFT_NEXT, ("RandomConv", ["pixels"], ["pixels_aug"])], "svea", "none"),
    "sac_paqc": (None, [("RandomShift", ["pixels"], ["pixels_aug"]), SHIFT, SHIFT_NEXT], "paqc", "none"),
    "pqda_q_orig": (GMM, [SHIFT_MASK, SHIFT_NEXT, FBDA], "q_orig", "none"),
    "pqda_gt_mask": ("GTMaskTransform:", [SHIFT_MASK, SHIFT_NEXT, FBDA], "paqc", "none"),
    "pqda_bg_only": (GMM, [SHIFT_MASK, SHIFT_NEXT, ("BackgroundReplace", ["pixels", "mask"], ["pixels_aug"])],
                     "paqc", "none"),
    "pqda_overlay": (None, [SHIFT, SHIFT_NEXT, OVERLAY], "paqc", "none"),
    "srm": (None, [SHIFT, SHIFT_NEXT, ("SpectrumRandomMask", ["pixels"], ["pixels"])], "none", "none"),
    "soda": (None, [("RandomShift", ["pixels"], ["pixels_shifted"]), SHIFT, SHIFT_NEXT,
                    ("RandomOverlay", ["pixels_shifted"], ["pixels_aug"])], "none", "soda"),
    "sgqn": (None, [SHIFT, SHIFT_NEXT, OVERLAY_SIDE], "q_orig", "sgqn"),
    "sgqn_paqc": (None, [SHIFT, SHIFT_NEXT, OVERLAY_SIDE], "paqc", "sgqn"),
    "sgqn_gmm": (GMM, [SHIFT_MASK, SHIFT_NEXT, OVERLAY_SIDE], "q_orig", "sgqn"),
    "smg": (None, [SHIFT, SHIFT_NEXT, OVERLAY_SIDE], "q_orig", "smg"),
    "smg_paqc": (None, [SHIFT, SHIFT_NEXT, OVERLAY_SIDE], "paqc", "smg"),
    "smg_gmm": (GMM, [SHIFT_MASK, SHIFT_NEXT, OVERLAY_SIDE], "q_orig", "smg"),
}


def test_the_table_covers_every_preset_and_the_readme_lists_each():
    presets = {p.stem for p in (ROOT / "configs" / "algo").glob("*.yaml")}
    assert set(TABLE) <= presets
    readme = (ROOT / "README.md").read_text()
    assert all(f"| `{p}`" in readme for p in TABLE)


@pytest.mark.parametrize("preset", sorted(TABLE))
def test_preset_builds_what_the_table_says(preset):
    cfg = compose("budget=smoke", f"algo={preset}", "augment.pool_size=8")
    mask, transforms, consistency, method = TABLE[preset]
    factory = make_mask_factory(cfg)
    built = None if factory is None else f"{type(factory()).__name__}:{getattr(factory(), 'method', '')}"
    assert built == mask
    got = [(type(t).__name__, [str(k) for k in t.in_keys], [str(k) for k in t.out_keys])
           for t in make_sampling_transforms(cfg)]
    assert got == [(name, list(i), list(o)) for name, i, o in transforms]
    assert (cfg.agent.consistency, cfg.method.kind) == (consistency, method)


def test_pqda_paper_is_pqda_with_a_background_per_stacked_frame():
    """The paper-literal preset differs from ``pqda`` in its name and background motion only (eq. 5, mean over heads)."""
    pqda, paper = (_flatten(OmegaConf.to_container(compose("budget=smoke", f"algo={p}"))) for p in ("pqda", "pqda_paper"))
    assert {k for k in pqda.keys() | paper.keys() if pqda.get(k, MISSING) != paper.get(k, MISSING)} == {"preset", "augment.motion"}
    assert (paper["augment.motion"], paper["agent.clean_action"], paper["agent.reduce_heads"]) == ("per_frame", "buffer", "mean")
    fbda = next(t for t in make_sampling_transforms(compose("budget=smoke", "algo=pqda_paper", "augment.pool_size=8"))
                if type(t).__name__ == "FBDATransform")
    assert fbda.motion == "per_frame"


def test_the_hyperparameter_table_names_keys_that_exist():
    """Every config key in ``results/methods/hyperparameters.md``'s "ours" column is one of the composed config's."""
    table = ROOT / "results" / "methods" / "hyperparameters.md"
    if not table.exists():
        pytest.skip(f"{table} is not in this checkout")
    cfg = compose("budget=paper", "algo=soda")
    ours = [line.split("|")[-2] for line in table.read_text().splitlines() if line.count("|") >= 5]
    key = r"`((?:agent|collect|buffer|env|eval|augment|mask|method|budget|task|algo)\.[\w.]+)`"  # old sections too
    keys = {k for cell in ours for k in re.findall(key, cell)}
    assert len(keys) > 20
    assert [k for k in sorted(keys) if OmegaConf.select(cfg, k, default=MISSING) is MISSING] == []
