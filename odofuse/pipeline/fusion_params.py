"""The ``fusion`` config group: which estimator, and the settings of each one."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from odofuse.errors import ConfigError
from odofuse.fusion.cascade import CascadeParams
from odofuse.fusion.joint import JointParams
from odofuse.fusion.peers import GtsamParams, PeerParams

__all__ = ["FusionParams", "ESTIMATORS"]

ESTIMATORS = ("joint", "cascade", "ekf", "ukf", "gtsam")


@dataclass(frozen=True)
class FusionParams:
    """Fusion settings.

    Attributes
    ----------
    estimator : ``joint`` (odofuse's error-state filter, the default), ``cascade`` (the
        thesis's cascaded particle filters), ``ekf``/``ukf`` (filterpy peers), ``gtsam``.
    particles : when set, the particle count of every cascade stage.
    resampling, ess_threshold : when set, override the cascade's resampling scheme
        (systematic, stratified, residual, multinomial) and ESS threshold.
    cascade, joint, peer, gtsam : per-estimator settings.
    """

    estimator: str = "joint"
    particles: int | None = None
    resampling: str | None = None
    ess_threshold: float | None = None
    cascade: CascadeParams = field(default_factory=CascadeParams)
    joint: JointParams = field(default_factory=JointParams)
    peer: PeerParams = field(default_factory=PeerParams)
    gtsam: GtsamParams = field(default_factory=GtsamParams)

    def __post_init__(self) -> None:
        if self.estimator not in ESTIMATORS:
            raise ConfigError(f"fusion.estimator: {self.estimator!r} is not one of "
                              f"{', '.join(ESTIMATORS)}")
        if self.particles is not None and self.particles < 1:
            raise ConfigError(f"fusion.particles: must be >= 1, got {self.particles}")

    def effective_cascade(self) -> CascadeParams:
        """The cascade settings with ``particles``/``resampling``/``ess_threshold`` applied."""
        c = self.cascade
        changes = {}
        if self.particles is not None:
            changes["position_stages"] = tuple(
                dataclasses.replace(s, particles=self.particles) for s in c.position_stages)
            changes["orientation_stages"] = tuple(
                dataclasses.replace(s, particles=self.particles) for s in c.orientation_stages)
        if self.resampling is not None:
            changes["resampling"] = self.resampling
        if self.ess_threshold is not None:
            changes["ess_threshold"] = self.ess_threshold
        return dataclasses.replace(c, **changes) if changes else c

    def settings(self) -> object:
        """The settings object of the chosen estimator."""
        return {"joint": self.joint, "cascade": self.effective_cascade(), "ekf": self.peer,
                "ukf": self.peer, "gtsam": self.gtsam}[self.estimator]
