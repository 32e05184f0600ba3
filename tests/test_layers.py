"""The package layers have no import cycles: the simulator (``urwpg_jax``) knows the packages built on it
(``strategies``, ``search``) only through the strategy-provider entry points (``urwpg_jax.plugins``), except
in the command-line front end (``urwpg_jax/commands``), which is the application on top of all three; the
engine knows missions only through its Protocol.

Checked statically (every import statement in the source, module level or inside functions), so a lazy
import that would close a cycle is caught too.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    """Top-level names of every module ``path`` imports (relative imports resolved within urwpg_jax)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg = path.relative_to(ROOT).with_suffix("").parts[:-1]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                out.add(".".join([*base, *(node.module.split(".") if node.module else [])]))
            else:
                out.add(node.module or "")
    return out


def test_simulator__imports_neither_strategies_nor_search():
    bad = []
    for path in sorted((ROOT / "urwpg_jax").rglob("*.py")):
        if "commands" in path.relative_to(ROOT).parts:
            continue
        for mod in _imports(path):
            if mod.split(".")[0] in ("strategies", "search"):
                bad.append(f"{path.relative_to(ROOT)} imports {mod}")
    assert not bad, "the simulator must reach strategies/search through urwpg_jax.plugins:\n" + "\n".join(bad)


def test_engine__does_not_import_missions():
    """What missions build on (the cycle, the collision pass, the state) does not import missions (rollout,
    above the missions, may)."""
    for name in ("engine.py", "observe.py", "collisions.py", "collisions_fast.py", "match_state.py", "state.py"):
        mods = _imports(ROOT / "urwpg_jax" / name)
        assert not any(m.startswith("urwpg_jax.missions") for m in mods), (name, sorted(mods))


def test_strategies__do_not_import_search():
    bad = [f"{p.relative_to(ROOT)} imports {m}" for p in sorted((ROOT / "strategies").rglob("*.py"))
           for m in _imports(p) if m.split(".")[0] == "search"]
    assert not bad, "\n".join(bad)
