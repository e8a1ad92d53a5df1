"""What a stage's code really depends on: the transitive closure of its ``reprolib`` imports.

A DVC stage reruns when one of its ``deps`` changes, so a module missing from the list makes
``dvc repro`` skip a stage whose code changed. :func:`source_closure` computes the list from the
static import graph (``ast``, no import is executed):

- ``import reprolib.a.b``, ``from reprolib.a import b`` (``b`` a module or a name), relative imports,
  imports inside functions;
- every package ``__init__.py`` on the way (Python executes them);
- entry-point strings such as ``"reprolib.envs.cartpole:CartPoleEnv"`` (gymnasium registrations load
  their module by name);
- files under an ``assets/`` folder of ``src/reprolib`` whose name appears in a module's source
  (URDF models loaded by PyBullet).

Sources are ``.py`` files, notebooks (their code cells; ``%``/``!`` lines are skipped) or scripts.
Paths are POSIX, relative to the project root, sorted.
"""
from __future__ import annotations

import ast
import json
import re
from functools import lru_cache
from pathlib import Path

from .provenance import PROJECT_ROOT

PACKAGE = "reprolib"
SRC = Path("src")
ENTRY_POINT = re.compile(r"^(reprolib(?:\.\w+)+):\w+$")


def source_text(path: Path) -> str:
    """Python source of a ``.py`` file or of a notebook's code cells (magics and shell lines dropped)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix != ".ipynb":
        return text
    cells = [c for c in json.loads(text)["cells"] if c["cell_type"] == "code"]
    lines = []
    for cell in cells:
        src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        lines += [ln for ln in src.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    return "\n".join(lines)


def module_file(module: str, root: Path = PROJECT_ROOT) -> Path | None:
    """``reprolib.a.b`` -> ``src/reprolib/a/b.py`` or ``.../b/__init__.py`` (relative to ``root``), if it exists."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    base = SRC.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if (root / candidate).is_file():
            return candidate
    return None


def _module_name(path: Path) -> str | None:
    """``src/reprolib/a/b.py`` -> ``reprolib.a.b`` (``__init__`` -> the package); None outside src."""
    if path.parts[:1] != SRC.parts:
        return None
    parts = list(path.with_suffix("").parts[1:])
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, root: Path = PROJECT_ROOT) -> set[str]:
    """The ``reprolib`` module names that the source at ``root / path`` imports or names by entry point."""
    tree = ast.parse(source_text(root / path), filename=str(path))
    own = _module_name(path)
    package = own if own and path.name == "__init__.py" else own.rpartition(".")[0] if own else ""
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)   # kept if it is a module
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = ENTRY_POINT.match(node.value)
            if match:
                found.add(match.group(1))
    return {m for m in found if m.split(".")[0] == PACKAGE}


def _with_parents(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


@lru_cache(maxsize=None)
def _asset_files(root: Path) -> tuple[Path, ...]:
    return tuple(sorted(p.relative_to(root) for p in (root / SRC / PACKAGE).rglob("assets/*") if p.is_file()))


def source_closure(*sources: str | Path, root: Path = PROJECT_ROOT) -> list[str]:
    """Every file of ``src/reprolib`` that ``sources`` import, transitively, plus the assets they name."""
    root = Path(root)
    todo = [Path(s) for s in sources]
    seen_files: set[Path] = set()
    closure: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen_files:
            continue
        seen_files.add(path)
        for module in imported_modules(path, root):
            for name in _with_parents(module):
                file = module_file(name, root)
                if file is not None and file not in closure:
                    closure.add(file)
                    todo.append(file)
    texts = [source_text(root / f) for f in closure]
    assets = {a for a in _asset_files(root) if any(a.name in t for t in texts)}
    return sorted(p.as_posix() for p in closure | assets)
