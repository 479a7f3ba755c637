"""The package's layout rules: networks do not import losses, the agent or the recipe helpers; no
module imports another module's private names."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "torchrl_pqda"


def imports(path: Path) -> list[tuple[str, list[str]]]:
    """``(module, names)`` of every ``import`` / ``from ... import`` in a file (names empty for ``import x``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            found += [(a.name, []) for a in node.names]
    return found


def test_networks_import_no_losses_agents_or_recipe_helpers():
    banned = ("torchrl_pqda.objectives", "torchrl_pqda.agents", "torchrl_pqda.runner.factories", "torchrl_pqda.runner.reporting",
              "torchrl_pqda.runner.checkpoint", "torchrl_pqda.evaluation")
    for path in (PACKAGE / "modules").rglob("*.py"):
        for module, _ in imports(path):
            assert not module.startswith(banned), f"{path.relative_to(PACKAGE)} imports {module}"


def test_no_module_imports_another_modules_private_names():
    """A package's own private modules (``objectives/_sac_internals.py``) are how it
    shares code inside itself; a private function or class reached from another module is not."""
    for path in PACKAGE.rglob("*.py"):
        for module, names in imports(path):
            if not module.startswith("torchrl_pqda"):
                continue
            source = PACKAGE.parent.joinpath(*module.split("."))
            own_modules = {p.stem for p in source.glob("_*.py")} if source == path.parent else set()
            private = [n for n in names if n.startswith("_") and not n.startswith("__") and n not in own_modules]
            assert not private, f"{path.relative_to(PACKAGE)} imports {private} from {module}"


def test_no_package_file_over_400_lines():
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py") if (n := len(p.read_text().splitlines())) > 400}
    assert not long, f"over 400 lines: {long}"


def test_components_never_import_the_run_layer_or_evaluation():
    """The floors: components (envs, data, media, modules, transforms, objectives, agents) import neither the run
    layer (``runner/``) nor ``evaluation/``; the run layer does not import ``evaluation/`` (evaluation builds on
    the runner's factories, never the other way round)."""
    components = ("envs", "data", "media", "modules", "transforms", "objectives", "agents")
    rules = {name: ("torchrl_pqda.runner", "torchrl_pqda.evaluation", "torchrl_pqda.policy_export")
             for name in components}
    rules["runner"] = ("torchrl_pqda.evaluation", "torchrl_pqda.policy_export")
    for folder, banned in rules.items():
        for path in (PACKAGE / folder).rglob("*.py"):
            for module, _ in imports(path):
                assert not module.startswith(banned), f"{path.relative_to(PACKAGE)} imports {module}"


def test_no_docstring_joins_its_lines_with_a_backslash():
    """A usage example continued with ``\\`` must write ``\\\\`` in a plain docstring: a single backslash before the
    newline joins the two lines, and ``--help`` (the scripts print their docstring) shows one long line."""
    root = PACKAGE.parent
    for path in [*PACKAGE.rglob("*.py"), *(root / "recipes").glob("*.py"), *(root / "bench").glob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            body = getattr(node, "body", None)
            if not (isinstance(body, list) and body and isinstance(body[0], ast.Expr)
                    and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str)):
                continue
            literal = body[0].value
            spanned = literal.end_lineno - literal.lineno + 1
            assert literal.value.count("\n") + 1 == spanned, (
                f"{path.relative_to(root)}:{literal.lineno}: the docstring joins lines (a '\\' before a newline)")
