"""`racecar grade`: a fixed, documented suite of cases (suite.yaml, loaded by suite.py) run in lockstep
against the follower and the safety controller in use, the stack's own follower or one of yours on
the bus in its place (run.py), and scored (scoring.py); and `racecar new follower`, a follower of
your own to start from (template/, examples/). docs/experiments/grading.md, docs/tutorial.md."""
