"""The README's Python example runs as written, pasted into a file and run as a script (it is the first thing a
TorchRL user copies; its parallel env needs the ``__main__`` guard, which ``exec`` inside pytest never showed)."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.mark.slow
def test_readme_python_blocks_run_as_scripts(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)
    assert blocks, "the README lost its Python example"
    for i, block in enumerate(blocks):
        script = tmp_path / f"example{i}.py"
        script.write_text(block)
        env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}  # the package sets it, as for a user
        proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300, check=False)
        assert proc.returncode == 0, f"README block {i}:\n{proc.stderr[-3000:]}"


def test_every_readme_command_is_in_the_smallest_form_check():
    """recipes/readme_commands.sh runs each README command in its smallest form: a command added to the README
    and not to it would go untried (make test is CI's)."""
    script = (README.parent / "recipes" / "readme_commands.sh").read_text()
    tried = set(re.findall(r'^try "((?:[^"\\]|\\.)*)"', script, flags=re.MULTILINE))
    tried = {t.replace('\\"', '"') for t in tried}
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(), flags=re.DOTALL)
    commands = {line.split("  #")[0].strip() for block in blocks for line in block.splitlines()
                if line.strip() and not line.lstrip().startswith("#")}
    assert commands - {"make test"} <= tried, sorted(commands - {"make test"} - tried)
