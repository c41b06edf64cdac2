"""Safety controller: reads `scan` itself, the car's `odom` and the
navigation's request, and publishes stops on drive/safety with a status on
safety/status (`node`). Two policies behind one interface (`assessment`): the
seed's fixed threshold in the front cone (`policy`) and the predictive stop
along the swept footprint (`predictive`, the default), registered by name in
`policies` and chosen by `controller` in safety.yaml. With no scan for
`stale_timeout` it stops the car. Importing the package registers the
policies, so safety.yaml validates against them."""
from services.safety import policies  # noqa: F401  (registers the policies)
