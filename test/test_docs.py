"""The docs say what the code does: values quoted from config/ match it, relative links resolve, every package has a README.

A value a document quotes as `` `name` = value `` (a number, a list of numbers, ``true``/``false``
or a backticked word) is the default of a parameter or model field ``name`` in ``config/``: the
test finds every such quote in every Markdown file of the repository and compares it with the
YAML files (``name`` may be dotted, ``gains.mcp.kp``, and matches a key ending in it).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = {".venv", "results", "build", "install", "log", ".git", "node_modules", ".pytest_cache", ".mypy_cache",
             ".ruff_cache"}
QUOTE = re.compile(r"`([A-Za-z_][A-Za-z0-9_.]*)`\s*=\s*(\[[^\]]*\]|`[^`]+`|-?\d[\d.eE+-]*|true|false)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _markdown_files() -> list[Path]:
    out = []
    for p in sorted(ROOT.rglob("*.md")):
        rel = p.relative_to(ROOT)
        if not any(part in SKIP_DIRS or part.startswith(".") for part in rel.parts[:-1]):
            out.append(p)
    return out


def _prose(text: str) -> str:
    """The text outside fenced code blocks."""
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


def _flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.update(_flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = tree
    return out


@pytest.fixture(scope="module")
def config_values() -> dict[str, Any]:
    values: dict[str, Any] = {}
    for f in sorted((ROOT / "config").rglob("*.yaml")):
        for k, v in _flatten(yaml.safe_load(f.read_text())).items():
            values[f"{f.relative_to(ROOT)}:{k}"] = v
    return values


def _parse(text: str) -> Any:
    if text.startswith("`"):
        return text.strip("`")
    return yaml.safe_load(text)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return str(a) == str(b)


def test_every_value_quoted_from_config_matches_it(config_values: dict[str, Any]) -> None:
    problems, checked = [], 0
    for md in _markdown_files():
        for name, text in QUOTE.findall(_prose(md.read_text())):
            candidates = {k: v for k, v in config_values.items()
                          if k.split(":", 1)[1] == name or k.endswith("." + name)}
            quoted = _parse(text)
            checked += 1
            if not candidates:
                problems.append(f"{md.relative_to(ROOT)}: `{name}` = {text}: no such key in config/")
            elif not any(_same(quoted, v) for v in candidates.values()):
                problems.append(f"{md.relative_to(ROOT)}: `{name}` = {text}, but config/ has "
                                + ", ".join(f"{k} = {v!r}" for k, v in candidates.items()))
    assert not problems, "\n".join(problems)
    assert checked >= 40  # the hardware contract and the package READMEs quote their values this way


def test_the_quote_check_catches_a_wrong_number(config_values: dict[str, Any]) -> None:
    name, text = QUOTE.findall("the arm's gain `kp` = 2000.0 N/m")[0]
    candidates = [v for k, v in config_values.items() if k.endswith("." + name)]
    assert candidates and not any(_same(_parse(text), v) for v in candidates)


def test_relative_links_in_every_markdown_file_resolve() -> None:
    broken = []
    files = _markdown_files()
    assert len(files) >= 10
    for md in files:
        for target in LINK.findall(_prose(md.read_text())):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue  # a URL, or an anchor in the same file
            path = target.split("#", 1)[0]
            if path and not (md.parent / path).exists():
                broken.append(f"{md.relative_to(ROOT)}: {target}")
    assert not broken, "\n".join(broken)


def test_every_package_has_a_readme() -> None:
    packages = sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))
    assert len(packages) >= 7
    missing = [p for p in packages if not (ROOT / "src" / p / "README.md").is_file()]
    assert not missing, f"packages without a README: {missing}"
