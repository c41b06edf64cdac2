"""mkdocs hook: the reference tables generated from the code, never copied by hand.

A page asks for one with a marker line: `<!-- generated: keys -->` (every key of runtime/keys.py with
its schema, publisher and meaning) or `<!-- generated: parameters -->` (every packaged parameter file
of runtime/params/, each value with the source its comment gives)."""
from __future__ import annotations

import re
from pathlib import Path

from runtime.keys import KEYS
from runtime.params import PARAM_DIR

MARKER = re.compile(r"^<!-- generated: (\w+) -->$", re.MULTILINE)
_ENTRY = re.compile(r"^(?P<indent> *)(?P<dash>- )?(?P<key>[A-Za-z_][\w]*):(?P<value>[^#]*?)\s*(?:#\s?(?P<note>.*))?$")
_COMMENT = re.compile(r"^(?P<indent> *)#(?P<continued>   )?\s?(?P<text>.*)$")


def key_table() -> str:
    """The key table: one row per key of runtime/keys.py."""
    rows = ["| key | schema | publisher | meaning |", "|---|---|---|---|"]
    for info in KEYS:
        message = info.message.__name__ if info.message is not None else "(no payload)"
        schema = f"{message} → {info.reply.__name__}" if info.reply is not None else message
        if info.key.startswith("alive/"):
            schema = "(liveliness token)"
        meaning = info.meaning.replace("|", "\\|")
        rows.append(f"| `{info.key}` | {schema} | {info.publisher} | {meaning} |")
    return "\n".join(rows)


def _escape(text: str) -> str:
    return text.replace("|", "\\|").strip()


def parameter_file_section(path: Path) -> str:
    """One parameter file as Markdown: its leading comment, then a table per run of values, the
    comments between them as paragraphs (a list's items are numbered: `inputs[0].name`)."""
    lines = path.read_text().splitlines()
    out: list[str] = [f"### `{path.relative_to(PARAM_DIR).as_posix()}`", ""]
    stack: list[tuple[int, str]] = []  # (indent, name) of the open mappings
    list_index: dict[tuple[int, str], int] = {}
    table_open = False
    paragraph: list[str] = []
    last_row: int | None = None

    def flush_paragraph() -> None:
        nonlocal table_open
        if paragraph:
            if table_open:
                out.append("")
                table_open = False
            out.extend([" ".join(paragraph), ""])
            paragraph.clear()

    for line in lines:
        if not line.strip():
            continue
        comment = _COMMENT.match(line)
        if comment:
            # `#   ...` under a value continues that value's note; any other comment is a paragraph
            if comment["continued"] and last_row is not None and table_open and not paragraph:
                out[last_row] = out[last_row][:-2] + " " + _escape(comment["text"]) + " |"
            else:
                paragraph.append(_escape(comment["text"]))
            continue
        entry = _ENTRY.match(line)
        if entry is None:
            raise ValueError(f"{path}: cannot read the line {line!r}")
        indent = len(entry["indent"]) + (2 if entry["dash"] else 0)
        level = indent - 1 if entry["dash"] else indent  # a list item closes the item before it
        while stack and stack[-1][0] >= level:
            stack.pop()
        if entry["dash"]:
            parent = stack[-1] if stack else (0, "")
            slot = (parent[0], parent[1])
            list_index[slot] = list_index.get(slot, -1) + 1
            stack.append((indent - 1, f"{parent[1]}[{list_index[slot]}]"))
        prefix = stack[-1][1] if stack else ""
        name = f"{prefix}.{entry['key']}" if prefix else entry["key"]
        value = entry["value"].strip()
        if not value:  # a mapping or a list opens
            stack.append((indent, name))
            if entry["note"]:
                paragraph.append(f"`{name}`: {_escape(entry['note'])}")
            continue
        flush_paragraph()
        if not table_open:
            out.extend(["| parameter | default | meaning and source |", "|---|---|---|"])
            table_open = True
        out.append(f"| `{name}` | `{_escape(value)}` | {_escape(entry['note'] or '')} |")
        last_row = len(out) - 1
    flush_paragraph()
    return "\n".join(out).rstrip() + "\n"


def parameter_reference() -> str:
    """Every packaged parameter file, the cars' files last."""
    files = sorted(PARAM_DIR.glob("*.yaml")) + sorted(PARAM_DIR.glob("cars/*.yaml"))
    return "\n".join(parameter_file_section(path) for path in files)


GENERATORS = {"keys": key_table, "parameters": parameter_reference}


def on_page_markdown(markdown: str, **_: object) -> str:
    """mkdocs' hook: each marker replaced by what it names; an unknown name fails the build."""
    def replace(match: re.Match) -> str:
        name = match.group(1)
        if name not in GENERATORS:
            raise ValueError(f"unknown generated section {name!r}: one of {sorted(GENERATORS)}")
        return GENERATORS[name]()
    return MARKER.sub(replace, markdown)
