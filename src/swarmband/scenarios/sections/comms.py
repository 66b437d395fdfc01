"""``[comms]`` -> the broadcast network (Section VI-A): period, latency, loss, GPS noise."""

from __future__ import annotations

from swarmband.scenarios.schema import CommsSection
from swarmband.sim import CommsModel


def comms(section: CommsSection | None) -> CommsModel:
    """The network of the section (its keys are the model's: period, latency, loss,
    gps_sigma, timeout); without one, a perfect network (the model's defaults)."""
    if section is None:
        return CommsModel()
    return CommsModel(**section.model_dump())
