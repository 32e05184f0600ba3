"""The original's C# strategy templates, ported as Python IStrategy files (load them by path).

``TEMPLATES`` maps a name to the file: ``template1v1``, ``template3v3``, ``template5v5``.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent

TEMPLATES: dict[str, Path] = {
    "template1v1": _HERE / "strategy1v1.py",
    "template3v3": _HERE / "strategy3v3.py",
    "template5v5": _HERE / "strategy5v5.py",
}


def path(name: str) -> Path:
    """The file of template ``name`` (one of ``TEMPLATES``)."""
    try:
        return TEMPLATES[name]
    except KeyError:
        raise KeyError(f"no strategy template {name!r}; choose one of {sorted(TEMPLATES)}") from None
