"""Crane controllers: map observations to actuator forces. They never import the twin."""

from __future__ import annotations

from typing import Any, Callable, Mapping

from controllers.base import Controller, ControllerConfigError, PlantInfo
from controllers.pid import HandTunedPid, PidGains

_FACTORIES: dict[str, Callable[[Mapping[str, Any]], Controller]] = {
    "pid": lambda cfg: HandTunedPid(PidGains.from_mapping(cfg, "pid gains")),
}


def names() -> list[str]:
    return list(_FACTORIES)


def make(name: str, config: Mapping[str, Any] | None = None) -> Controller:
    """Build a controller by its CLI name; ``config`` overrides its default gains."""
    if name not in _FACTORIES:
        raise ControllerConfigError(f"unknown controller '{name}'; choose one of: {', '.join(_FACTORIES)}")
    return _FACTORIES[name](dict(config or {}))


__all__ = ["Controller", "ControllerConfigError", "PlantInfo", "make", "names"]
