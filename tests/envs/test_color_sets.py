"""DMC-GB's colour files: a file that is not one, or a set with a bad colour, is refused naming the file."""

import re

import pytest
import torch

from torchrl_pqda.envs.color_sets import load_color_file


@pytest.mark.parametrize("content,message", [
    (b"red green blue\n", "is not DMC-GB's color"), (bytes(range(256)) * 4, "is not DMC-GB's color"),
    ([{"self_rgb": [0.1, 0.2]}], r"set 0 self_rgb: expected 3 finite values in \[0, 1\]"),
    ([{"self_rgb": [0.1, float("nan"), 0.2]}], "set 0 self_rgb: expected 3 finite"),
    ([{"self_rgb": [0.1, 0.2, 0.3]}, {"skybox_rgb": [0.1, 1.5, 0.3]}], "set 1 skybox_rgb: expected"),
])
def test_bad_colour_files_are_refused_naming_the_file(tmp_path, content, message):
    path = tmp_path / "color_easy.pt"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        import numpy as np

        torch.save([{k: np.array(v) for k, v in s.items()} for s in content], path)
    with pytest.raises(ValueError, match=rf"colour file '{re.escape(str(path))}' .*{message}"):
        load_color_file(path)
