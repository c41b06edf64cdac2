"""The tools above the services, grouped by job: `stack` (running one), `operate` (a running car),
`recording` (record and replay), `view` (live views), `evaluation` (scenarios, metrics, faults),
`fleet` (several cars), `experiments`, `sweep` and `grading` (`racecar grade`, `racecar new follower`),
with `security` for the bus's credentials; `cli` is the `racecar` command. Nothing below this package
imports it."""
