"""Lines that a tool rewrites in place (a status, a progress count, an experiment's runs): on a
terminal one line, cut to its width so it never wraps (a wrapped line is not rewritten by a carriage
return, so every refresh would add one); into a pipe or a log, one whole line per refresh and no
control characters."""
from __future__ import annotations

import os
import shutil
import sys
import time
from typing import Iterable, Iterator, TextIO, TypeVar

T = TypeVar("T")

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


class RunProgress:
    """An experiment's runs: tqdm's bar on a terminal; into a pipe or a log, one line per run done
    (tqdm would write its carriage returns there). Iterate it as the jobs; `set_postfix_str` names
    the run under way."""

    def __init__(self, jobs: Iterable[T], desc: str, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.jobs = list(jobs)
        self.desc = desc
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.postfix = ""
        self.bar = None
        if enabled and self.stream.isatty():
            from tqdm import tqdm  # the tools' extra, only where a bar is drawn

            self.bar = tqdm(self.jobs, desc=desc, unit="run", file=self.stream)

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def __iter__(self) -> Iterator[T]:
        if self.bar is not None:
            yield from self.bar
            return
        started = time.monotonic()
        for done, job in enumerate(self.jobs, 1):
            yield job
            if self.enabled:
                self.stream.write(f"{self.desc}: {done}/{len(self.jobs)} runs in {time.monotonic() - started:.0f} s"
                                  f" (last: {self.postfix})\n")
                self.stream.flush()
