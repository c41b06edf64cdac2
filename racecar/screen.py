"""Lines that a tool rewrites in place (a status, a progress count): on a terminal one line, cut to
its width so it never wraps (a wrapped line is not rewritten by a carriage return, so every refresh
would add one); into a pipe or a log, one whole line per refresh and no control characters."""
from __future__ import annotations

import os
import shutil
import sys
from typing import TextIO

ELLIPSIS = "…"
CLEAR_TO_END = "\033[K"


def columns(stream: TextIO) -> int:
    """The width of the terminal `stream` writes to (the terminal itself: a COLUMNS inherited from
    another terminal is wrong here), else COLUMNS, else 80."""
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (OSError, ValueError, AttributeError):
        return shutil.get_terminal_size().columns


def fit(line: str, width_columns: int) -> str:
    """`line` cut to `width_columns` minus one: some terminals wrap on the last column."""
    width = width_columns - 1
    return line if len(line) <= width else line[:max(0, width - len(ELLIPSIS))] + ELLIPSIS


class LiveLine:
    """One rewritable line on `stream`: `show(text)` replaces it on a terminal, appends a line elsewhere;
    `done(text)` leaves the final text on a line of its own."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.interactive = self.stream.isatty()
        self.shown = False

    def show(self, text: str) -> None:
        if self.interactive:
            self.stream.write("\r" + fit(text, columns(self.stream)) + CLEAR_TO_END)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.shown = True

    def done(self, text: str | None = None) -> None:
        """End the live line: `text` in its place (whole), or just a new line after it."""
        if self.interactive and self.shown:
            self.stream.write("\r" + CLEAR_TO_END if text is not None else "\n")
        if text is not None:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.shown = False
