"""A grade's scores (pure): what a case's run is worth, from the sim's ground truth.

A wall case scores

    0                                          if the car touched anything, or never reached the end zone
    100 / (1 + ALPHA * loss) * (1 - stuck / T)  otherwise

`loss` is mean |d - d*| over the run: d the true distance from the LiDAR to the followed wall (the
nearest wall on that side, from the map, noise-free), d* the desired distance
(racecar/evaluation/metrics.py `mean_abs_error_m`). The MIT wall_follower tests' score has this form,
1 / (alpha * loss + 1), with an alpha they do not publish: ours, ALPHA, halves the score at a loss of
0.1 m. Their loss reads d from the beams 0-1.5 m ahead on the followed side (`mit_loss_m`); it is
printed beside, but not scored, for where a doorway or the end of a wall opens beside the car those
beams see through it, and a run that holds the wall exactly would be charged for the map. `stuck` is
the sim time during which the car had covered less than 0.1 m in the last 5 s, `T` the case's run time.

A safety case (a cone ahead) scores 0 if the car touched the cone (or anything) or was not at rest in
front of it at the end; otherwise by the gap it stopped at, bumper to cone: 100 within the seed's target
of 0.3 +- 0.1 m, falling linearly to 0 at no gap, and to 0 at 1 m beyond the band (a stop that far short
is a car that cannot get anywhere).

A part's score is the mean of its cases'; the overall score, the mean of every case's."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from racecar.evaluation.metrics import reached, stuck_time
from schemas import VehicleState

ALPHA_PER_M = 10.0  # ours: a loss of 0.1 m halves the score (the MIT test's alpha is not published)
STOP_BAND_M = (0.2, 0.4)  # the seed's target gap, 0.3 +- 0.1 m (safety.yaml `margin`)
STOP_FALLOFF_M = 1.0  # m beyond the band at which a stop scores 0
FULL = 100.0


@dataclass(frozen=True)
class CaseResult:
    """One case's run and its score: the figures the tables print."""

    case: str
    part: str
    side: int
    speed: float
    desired_distance: float
    score: float
    mit_loss_m: float | None
    mean_abs_error_m: float | None
    collided: bool
    stuck_s: float
    reached_end: bool | None  # None: the case has no end zone
    stopped_gap_m: float | None  # safety cases: bumper to cone at rest; None: no stop
    time_s: float
    distance_m: float
    safety_stops: int
    trajectory_hash: str | None

    def as_dict(self) -> dict:
        return asdict(self)




def stopped_gap(states: list[VehicleState]) -> float | None:
    """Bumper to the nearest obstacle with the car at rest at the end, no contact; None otherwise."""
    running = [s for s in states if not s.paused]
    if not running or running[-1].speed != 0.0 or any(s.collided for s in running):
        return None
    gap = next((s.obstacle_clearance for s in reversed(running) if s.obstacle_clearance is not None), None)
    return round(gap, 3) if gap is not None else None


def wall_score(loss: float | None, collided: bool, reached_end: bool, stuck_s: float, time_s: float) -> float:
    if collided or not reached_end or loss is None:
        return 0.0
    moving = 1.0 - min(stuck_s, time_s) / time_s if time_s > 0 else 0.0
    return round(FULL / (1.0 + ALPHA_PER_M * loss) * moving, 1)


def safety_score(collided: bool, gap: float | None) -> float:
    if collided or gap is None:
        return 0.0
    low, high = STOP_BAND_M
    if gap < low:
        return round(FULL * gap / low, 1)
    if gap <= high:
        return FULL
    return round(FULL * max(0.0, 1.0 - (gap - high) / STOP_FALLOFF_M), 1)


def case_result(case, states: list[VehicleState], metrics: dict) -> CaseResult:
    """The run of `case` (a suite.Case) from its ground truth and its scenario metrics
    (racecar.evaluation.metrics.scenario_metrics, with safety_stops and trajectory_hash)."""
    running = [s for s in states if not s.paused]
    end = (case.end.x, case.end.y, case.end.radius) if case.end else None
    reached_end = any(reached(s, end) for s in running) if end else None
    stuck, collided, loss = stuck_time(running), bool(metrics["collided"]), metrics["mean_abs_error_m"]
    gap = stopped_gap(running) if case.part == "safety" else None
    if case.part == "safety":
        score = safety_score(collided, gap)
    else:
        score = wall_score(loss, collided, bool(reached_end), stuck, metrics["time_s"])
    return CaseResult(case.name, case.part, case.side, case.speed, case.desired_distance, score,
                      metrics["mit_loss_m"], loss, collided, stuck, reached_end, gap, metrics["time_s"],
                      metrics["distance_m"], metrics["safety_stops"], metrics["trajectory_hash"])


def summary(results: list[CaseResult]) -> dict[str, float]:
    """Each part's mean score and the overall mean, over the cases run."""
    out = {}
    for part in dict.fromkeys(r.part for r in results):
        scores = [r.score for r in results if r.part == part]
        out[part] = round(sum(scores) / len(scores), 1)
    out["overall"] = round(sum(r.score for r in results) / len(results), 1) if results else 0.0
    return out
