"""Evaluation: scenario files and runs, their metrics from ground truth, fleets, the fault matrix, Ray."""
