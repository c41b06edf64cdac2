"""The follower's speeds held to the car's (car.yaml `max_speed`): a parameter file, a flag or a
run-time `param set` that would ask for more, or for a negative speed, is refused whole with the
limit named. The mux clamps whatever reaches it as well (services/mux/arbiter.py): two places, so
a follower of someone else's can't outrun the car either."""
from __future__ import annotations

from runtime.params import CarParams, ParamError, WallFollowerParams


def commanded_speeds(params: WallFollowerParams) -> dict[str, float]:
    """Every speed the follower may command, by its parameter's dotted name: a tuning model names
    its speeds in `commanded_speeds`."""
    tuned = {f"{section}.{name}": getattr(tuning, name) for section, tuning in params.sections().items()
             for name in getattr(tuning, "commanded_speeds", ())}
    return {"velocity": params.velocity, **tuned, "recovery.speed": params.recovery.speed}


def check_speeds(params: WallFollowerParams, car: CarParams) -> WallFollowerParams:
    """`params`, or ParamError naming each speed outside [0, the car's max_speed]."""
    wrong = [f"{name}={speed:g} m/s is {'negative' if speed < 0 else 'above the car limit'}: a follower's speeds "
             f"are 0..{car.max_speed:g} m/s (car max_speed)"
             for name, speed in commanded_speeds(params).items() if not 0.0 <= speed <= car.max_speed]
    if wrong:
        raise ParamError("; ".join(wrong))
    return params
