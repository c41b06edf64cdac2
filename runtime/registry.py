"""The controllers of one role by name: a wall follower, a safety policy. Each is registered
once, where the controllers are (services/wall_follower/followers.py, services/safety/policies.py),
with what builds it, its tuning model (runtime/params) and the section of the YAML file that
tuning is read from (its name, by default):

    FOLLOWERS = Registry(WallFollowerParams)
    FOLLOWERS.register("pursuit", Pursuit, PursuitParams)   # wall_follower.yaml: controller: pursuit, pursuit: {...}

Everything that offers the choice asks the registry: the role's parameters (`controller`'s
allowed values, each section validated by its model: `RoleParams`), the services' `--controller`,
the tools' `--controllers`, the scenario files, the parameter server. An unknown name is refused,
naming the registered ones."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from runtime.params import ParamError, Params, RoleParams

F = TypeVar("F")  # what builds a controller of the role: its class, as a rule


@dataclass(frozen=True)
class Controller(Generic[F]):
    """One registered controller of a role."""

    name: str  # as `controller` in the role's YAML file names it
    factory: F
    tuning: type[Params] | None  # its tuning model; None: it has none (it reads the role's own fields)
    section: str | None  # the YAML section its tuning is read from; None without a tuning model


class Registry(Generic[F]):
    """The controllers of the role whose parameters are `params`, in the order they were registered."""

    def __init__(self, params: type[RoleParams]) -> None:
        if params.registry is not None:
            raise ValueError(f"{params.__name__} has a registry already")
        self.params = params
        self.role = params.role
        self._controllers: dict[str, Controller[F]] = {}
        params.registry = self

    def register(self, name: str, factory: F, tuning: type[Params] | None = None, section: str | None = None) -> F:
        """Make `name` a choice of the role, built by `factory`; its tuning, if it has a model, is
        the YAML section `section` (default: `name`). Returns `factory`."""
        if not name.isidentifier():
            raise ValueError(f"{name!r} cannot name a {self.role}: a name is letters, digits and _")
        if name in self._controllers:
            raise ValueError(f"a {self.role} named {name!r} is registered already")
        if tuning is None and section is not None:
            raise ValueError(f"{name}: a section needs a tuning model to validate it")
        section = (section or name) if tuning is not None else None
        if section is not None:
            if section in self.params.model_fields or hasattr(self.params, section):
                raise ValueError(f"{name}: the section {section!r} is a name of {self.params.__name__} already")
            shared = self.sections().get(section)
            if shared is not None and shared is not tuning:
                raise ValueError(f"{name}: the section {section!r} is read by {shared.__name__} already")
        self._controllers[name] = Controller(name, factory, tuning, section)
        return factory

    def unregister(self, name: str) -> None:
        """Take `name` off the role's choices (a test's controller, once the test is over)."""
        self.controller(name)
        del self._controllers[name]

    def names(self) -> tuple[str, ...]:
        """The registered names, in the order they were registered."""
        return tuple(self._controllers)

    def __contains__(self, name: object) -> bool:
        return name in self._controllers

    def controller(self, name: str) -> Controller[F]:
        """The controller registered as `name`; ParamError naming the registered ones otherwise."""
        try:
            return self._controllers[name]
        except KeyError:
            raise ParamError(self.params.unknown(name)) from None

    def factory(self, name: str) -> F:
        """What builds the controller registered as `name`; ParamError naming the registered ones otherwise."""
        return self.controller(name).factory

    def sections(self) -> dict[str, type[Params]]:
        """Each YAML section a registered controller's tuning is read from, with its model."""
        return {c.section: c.tuning for c in self._controllers.values() if c.section is not None and c.tuning}
