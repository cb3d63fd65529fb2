"""Crane controllers: map observations to actuator forces. They never import the twin."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Mapping

from controllers.base import Controller, ControllerConfigError, PlantInfo
from controllers.pid import HandTunedPid, PidGains
from controllers.pid2dof import TwoDofGains, TwoDofPid
from controllers.lqr import DEFAULT_WEIGHTS, LqrTransfer
from controllers.shaping import ShapedTransfer


def _two_dof(cfg: Mapping[str, Any]) -> TwoDofPid:
    cfg = dict(cfg)
    reference = cfg.pop("reference", "step")
    return TwoDofPid(TwoDofGains.from_mapping(cfg, "pid gains"), reference=reference)


#: Weights `cranetwin train` writes and NNP-PID loads unless told otherwise.
WEIGHTS_DIR = Path(__file__).resolve().parents[1] / "models" / "nn"


def _nnp_pid(cfg: Mapping[str, Any]) -> Controller:
    from controllers.nnp_pid import NnpPid  # torch loads only when this controller is used

    cfg = dict(cfg)
    allowed = {"predictor", "tuner", "lr", "momentum", "learn", "seed"}
    unknown = sorted(set(cfg) - allowed)
    if unknown:
        raise ControllerConfigError(f"nnp-pid config: unknown field '{unknown[0]}'; known: "
                                    f"{', '.join(sorted(allowed))}")
    # No tuner weights by default: the tuner then starts exactly as the fixed-gain PID (its
    # output layer is zero), which measured better than starting from pretrained weights.
    tuner = cfg.pop("tuner", None)
    return NnpPid(cfg.pop("predictor", WEIGHTS_DIR / "predictor.pt"), tuner or None, **cfg)


_FACTORIES: dict[str, Callable[[Mapping[str, Any]], Controller]] = {
    "pid": _two_dof,
    "sway-pid": lambda cfg: HandTunedPid(PidGains.from_mapping(cfg, "sway-pid gains")),
    "zv": lambda cfg: ShapedTransfer("zv", **_floats(cfg, ("kp", "kd", "zeta"), "zv gains")),
    "zvd": lambda cfg: ShapedTransfer("zvd", **_floats(cfg, ("kp", "kd", "zeta"), "zvd gains")),
    "nnp-pid": _nnp_pid,
    "lqr": lambda cfg: LqrTransfer(
        reference=dict(cfg).pop("reference", "zv"),
        **_floats({k: v for k, v in cfg.items() if k != "reference"}, tuple(DEFAULT_WEIGHTS),
                  "lqr gains")),
}


def _floats(cfg: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> dict[str, float]:
    unknown = sorted(set(cfg) - set(allowed))
    if unknown:
        raise ControllerConfigError(f"{where}: unknown field '{unknown[0]}'; known: {', '.join(allowed)}")
    try:
        return {k: float(v) for k, v in cfg.items()}
    except (TypeError, ValueError):
        raise ControllerConfigError(f"{where}: every field must be a number") from None


def names() -> list[str]:
    return list(_FACTORIES)


def make(name: str, config: Mapping[str, Any] | None = None) -> Controller:
    """Build a controller by its CLI name; ``config`` overrides its default gains."""
    if name not in _FACTORIES:
        raise ControllerConfigError(f"unknown controller '{name}'; choose one of: {', '.join(_FACTORIES)}")
    return _FACTORIES[name](dict(config or {}))


__all__ = ["Controller", "ControllerConfigError", "PlantInfo", "make", "names"]
