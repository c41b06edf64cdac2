"""Lines a tool rewrites (racecar/screen.py): cut to the width on a terminal, whole lines elsewhere."""
from __future__ import annotations

import io

from racecar.screen import LiveLine, RunProgress, fit


def test_a_line_is_cut_one_short_of_the_width():
    assert fit("x" * 100, 80) == "x" * 78 + "…" and len(fit("x" * 100, 80)) == 79
    assert fit("short", 80) == "short"


def test_into_a_pipe_a_live_line_is_whole_lines():
    out = io.StringIO()  # not a terminal
    live = LiveLine(out)
    live.show("recording: 1 message")
    live.show("recording: 2 messages")
    live.done("recorded: 2 messages")
    assert out.getvalue() == "recording: 1 message\nrecording: 2 messages\nrecorded: 2 messages\n"


def test_an_experiment_into_a_log_writes_a_line_per_run_and_no_carriage_return():
    out = io.StringIO()
    progress = RunProgress(["a", "b", "c"], "table1", stream=out)
    seen = []
    for job in progress:
        progress.set_postfix_str(f"run {job}")
        seen.append(job)
    lines = out.getvalue().splitlines()
    assert seen == ["a", "b", "c"] and "\r" not in out.getvalue()
    assert [line.split(" runs")[0] for line in lines] == ["table1: 1/3", "table1: 2/3", "table1: 3/3"]
    assert lines[-1].endswith("(last: run c)")
    quiet = io.StringIO()
    assert list(RunProgress([1, 2], "table2", enabled=False, stream=quiet)) == [1, 2] and quiet.getvalue() == ""
