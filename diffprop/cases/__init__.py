"""Built-in case files (``<name>.toml`` with their tables) shipped inside the package.

:func:`builtin_cases` is the one list of them (``diffprop --help``, every ``--case`` help, the
error for an unknown name): each ``<name>.toml`` in this folder is a case, and its one-line
description is the first sentence of the file's first comment line (a leading ``<name>:`` is
dropped). A new case needs nothing but its TOML file with such a first line.
"""

from __future__ import annotations

import re
from importlib import resources

__all__ = ["builtin_case_descriptions", "builtin_cases", "case_description"]

_MAX_DESCRIPTION = 100          # characters of a description


def _first_sentence(text: str) -> str:
    """Text up to the first full stop that is followed by blank space, outside parentheses."""
    depth = 0
    for i, ch in enumerate(text):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth = max(depth - 1, 0)
        elif ch == "." and depth == 0 and (i + 1 == len(text) or text[i + 1].isspace()):
            return text[:i]
    return text


def case_description(name: str, toml_text: str) -> str:
    """One line describing a case: the first sentence of its first comment line, without a
    leading ``name:`` (empty when the file does not start with a comment)."""
    for line in toml_text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if not stripped.startswith("#"):
            return ""
        text = stripped.lstrip("#").strip()
        text = re.sub(rf"^{re.escape(name)}\s*:\s*", "", text)
        text = _first_sentence(text).strip()
        if len(text) > _MAX_DESCRIPTION:
            text = text[: _MAX_DESCRIPTION - 3].rstrip() + "..."
        return text
    return ""


def builtin_cases() -> dict[str, str]:
    """``{name: one-line description}`` of the built-in cases, sorted by name."""
    root = resources.files(__name__)
    out = {}
    for entry in sorted(root.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            name = entry.name[: -len(".toml")]
            out[name] = case_description(name, entry.read_text(encoding="utf-8"))
    return out


def builtin_case_descriptions(indent: str = "  ") -> str:
    """The built-in cases as lines ``<indent>name  description`` (for help texts)."""
    cases = builtin_cases()
    width = max((len(n) for n in cases), default=0)
    return "\n".join(f"{indent}{name:<{width}}  {text}".rstrip() for name, text in cases.items())
