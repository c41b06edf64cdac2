"""A service's parameters on the bus, as a ROS 2 node's parameter services:
`<service>/params/get` answers them (read-only, so the monitor role may ask),
`<service>/params/set` takes a partial `ParamsUpdate`, validates the result as
a whole and applies it, or refuses it with the reason and changes nothing."""
from __future__ import annotations

from typing import Callable, Generic, TypeVar

from runtime import keys
from runtime.bus import Node
from runtime.params import Params, revised
from schemas import ParamsReply, ParamsUpdate

P = TypeVar("P", bound=Params)  # the service's parameter model


class ParamServer(Generic[P]):
    """The node's `<service>/params/get` and `/set` queryables, for parameters of the service's model `P`."""

    def __init__(self, node: Node, current: Callable[[], P], apply: Callable[[P], None]) -> None:
        """`current()` gives the parameters in force; `apply(new)` puts validated ones in force
        (it may raise ValueError to refuse a change the service cannot make while running)."""
        self.node = node
        self.current = current
        self.apply = apply
        node.queryable(keys.PARAMS_GET.format(service=node.name), None, self.get, self.refuse)
        node.queryable(keys.PARAMS_SET.format(service=node.name), ParamsUpdate, self.set, self.refuse)

    def get(self) -> ParamsReply:
        """The parameters in force."""
        return ParamsReply(ok=True, message="current parameters", params=self.current().model_dump())

    def set(self, update: ParamsUpdate) -> ParamsReply:
        """Merge `update` into the parameters in force and apply the result, validated whole; a ValueError
        (a bad value, or `apply` refusing) changes nothing and is answered by `refuse`."""
        self.apply(revised(self.current(), update.values))  # a ParamError (a ValueError) is refused and counted
        changed = ", ".join(f"{k}={v}" for k, v in update.values.items())
        self.node.log.info("parameters changed: %s", changed)
        return ParamsReply(ok=True, message=f"changed {changed}", params=self.current().model_dump())

    def refuse(self, reason: str) -> ParamsReply:
        """The reply to a refused query: `reason`, and the parameters in force, unchanged."""
        return ParamsReply(ok=False, message=reason, params=self.current().model_dump())
