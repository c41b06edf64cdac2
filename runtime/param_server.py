"""A service's parameters on the bus, as a ROS 2 node's parameter services:
`<service>/params/get` answers them (read-only, so the monitor role may ask),
`<service>/params/set` takes a partial `ParamsUpdate`, validates the result as
a whole and applies it, or refuses it with the reason and changes nothing."""
from __future__ import annotations

from typing import Callable

from runtime import keys
from runtime.bus import Node
from runtime.params import Params, revised
from schemas import ParamsReply, ParamsUpdate


class ParamServer:
    def __init__(self, node: Node, current: Callable[[], Params], apply: Callable[[Params], None]) -> None:
        """`current()` gives the parameters in force; `apply(new)` puts validated ones in force
        (it may raise ValueError to refuse a change the service cannot make while running)."""
        self.node = node
        self.current = current
        self.apply = apply
        node.queryable(keys.PARAMS_GET.format(service=node.name), None, self.get, self.refuse)
        node.queryable(keys.PARAMS_SET.format(service=node.name), ParamsUpdate, self.set, self.refuse)

    def get(self) -> ParamsReply:
        return ParamsReply(ok=True, message="current parameters", params=self.current().model_dump())

    def set(self, update: ParamsUpdate) -> ParamsReply:
        self.apply(revised(self.current(), update.values))  # a ParamError (a ValueError) is refused and counted
        changed = ", ".join(f"{k}={v}" for k, v in update.values.items())
        self.node.log.info("parameters changed: %s", changed)
        return ParamsReply(ok=True, message=f"changed {changed}", params=self.current().model_dump())

    def refuse(self, reason: str) -> ParamsReply:
        return ParamsReply(ok=False, message=reason, params=self.current().model_dump())
