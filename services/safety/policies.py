"""The safety policies by name, as `controller` in safety.yaml names them."""
from __future__ import annotations

from runtime.params import CarParams, SafetyParams
from services.safety.assessment import SafetyPolicy
from services.safety.policy import ThresholdSafety
from services.safety.predictive import PredictiveSafety


def make_policy(params: SafetyParams, car: CarParams, scan_period: float) -> SafetyPolicy:
    if params.controller == "seed":
        return ThresholdSafety(params)
    return PredictiveSafety(params, car, scan_period)
