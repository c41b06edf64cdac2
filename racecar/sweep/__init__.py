"""Parameter sweeps of the whole stack: a spec (spec.py), its trials as lockstep scenario runs (trial.py),
scheduled by Ray Tune on this machine or a cluster (tune_runner.py), and their results (results.py)."""
