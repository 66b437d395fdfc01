"""The direction of the band flow N_perp: towards the formation's front or its back."""

from __future__ import annotations

from typing import Literal

from swarmband.errors import InvalidInput

Flow = Literal["front", "back"]


def flow_sign(flow: Flow) -> float:
    """+1 for a band flow towards the formation's front (+x), -1 towards its back.

    Raises:
        ValueError: anything but ``"front"`` or ``"back"``.
    """
    if not isinstance(flow, str):
        raise InvalidInput(f"flow = {flow!r} is not allowed: must be 'front' or 'back'")
    if flow == "front":
        return 1.0
    if flow == "back":
        return -1.0
    raise InvalidInput(f"flow = {flow!r} is not allowed: must be 'front' or 'back'")
