"""Wall follower: turns each wall estimate into a drive command on
drive/nav_0 and a status on wall_follower/status (`node`). Two controllers
behind one interface (`plan`): the seed's PD law (`controller`) and pure
pursuit of the offset path with corner planning and speed caps (`pursuit`,
the default), registered by name in `followers` and chosen by `controller`
in wall_follower.yaml; parameters change at run time on wall_follower/params
(`updates`). Importing the package registers the followers, so wall_follower.yaml
validates against them."""
from services.wall_follower import followers  # noqa: F401  (registers the followers)
