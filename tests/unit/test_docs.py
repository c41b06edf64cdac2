"""The documentation against the code: the generated tables hold every key and every packaged
parameter, the layout section names every module, and no user-facing page names an internal issue."""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest
import yaml

from runtime.keys import KEYS
from runtime.params import PARAM_DIR

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PACKAGES = ("schemas", "runtime", "services", "racecar", "benchmarks")


def _hook():
    spec = importlib.util.spec_from_file_location("docs_reference_hook", DOCS / "hooks" / "reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _leaves(value, prefix=""):
    if isinstance(value, dict):
        for key, inner in value.items():
            yield from _leaves(inner, f"{prefix}.{key}" if prefix else key)
    elif isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
        for index, item in enumerate(value):
            yield from _leaves(item, f"{prefix}[{index}]")
    else:
        yield prefix


def test_key_table_lists_every_key_with_its_schema():
    table = _hook().key_table()
    for info in KEYS:
        row = next((line for line in table.splitlines() if line.startswith(f"| `{info.key}` |")), None)
        assert row is not None, f"the key table misses `{info.key}`"
        for model in (info.message, info.reply):
            if model is not None:
                assert model.__name__ in row, f"the row of {info.key} does not name {model.__name__}"


@pytest.mark.parametrize("path", sorted(PARAM_DIR.glob("*.yaml")) + sorted(PARAM_DIR.glob("cars/*.yaml")),
                         ids=lambda p: p.relative_to(PARAM_DIR).as_posix())
def test_parameter_reference_lists_every_packaged_value_with_its_default(path):
    section = _hook().parameter_file_section(path)
    for name in _leaves(yaml.safe_load(path.read_text()) or {}):
        assert re.search(rf"^\| `{re.escape(name)}` \| `[^`]+` \|", section, re.MULTILINE), \
            f"{path.name}: the parameter reference misses {name}"


def test_generated_sections_are_asked_for_by_their_pages():
    hook = _hook()
    asked = {match for page in DOCS.rglob("*.md") for match in hook.MARKER.findall(page.read_text())}
    assert asked == set(hook.GENERATORS)


def _layout_block() -> str:
    text = (DOCS / "contributing.md").read_text()
    start = text.index("## Layout")
    return text[start:text.index("\n## ", start + 1)]


def _modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name in ("__init__.py", "__main__.py") or "json" in path.parts:
                continue
            yield path.relative_to(ROOT)


def test_layout_section_names_every_folder_and_module():
    layout = _layout_block()
    words = set(re.findall(r"[A-Za-z_][\w]*", layout))
    missing = [str(module) for module in _modules() if module.stem not in words]
    folders = sorted({module.parent for module in _modules() if module.parent.name not in PACKAGES})
    missing += [f"{folder}/" for folder in folders if f"{folder.name}/" not in layout]
    assert missing == [], f"docs/contributing.md's layout section misses: {', '.join(missing)}"


USER_FACING = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


@pytest.mark.parametrize("page", USER_FACING, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_user_facing_page_names_an_internal_issue(page):
    text = page.read_text()
    if page.name == "parameters.md":
        text += _hook().parameter_reference()
    found = re.findall(r"\bissues? #?\d+", text, re.IGNORECASE)
    assert found == [], f"{page.name}: {found}"


def test_readme_is_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 200
