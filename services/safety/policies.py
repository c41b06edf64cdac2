"""The safety policies by name, as `controller` in safety.yaml names them. A policy is one module
(a class with the `SafetyPolicy` interface of assessment.py, built from the safety parameters, the
car and the scan period) and one line here, with its tuning model (runtime/params): safety.yaml's
section of its name, which the policy reads (`params.seed`, `params.predictive`)."""
from __future__ import annotations

from typing import Callable

from runtime.params import CarParams, PredictiveParams, SafetyParams, ThresholdParams
from runtime.registry import Registry
from services.safety.assessment import SafetyPolicy
from services.safety.policy import ThresholdSafety
from services.safety.predictive import PredictiveSafety

POLICIES: Registry[Callable[[SafetyParams, CarParams, float], SafetyPolicy]] = Registry(SafetyParams)
POLICIES.register("seed", ThresholdSafety, ThresholdParams)
POLICIES.register("predictive", PredictiveSafety, PredictiveParams)


def make_policy(params: SafetyParams, car: CarParams, scan_period: float) -> SafetyPolicy:
    """A fresh policy of the kind `params.controller` names; ParamError for an unregistered one."""
    return POLICIES.factory(params.controller)(params, car, scan_period)
