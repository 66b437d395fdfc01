"""``[formation]`` -> the formation plan: the base formation, its stages and changes, the
N_perp band flow and the spacing mode (the paper's (28), or the even-spacing controller)."""

from __future__ import annotations

from collections.abc import Set

from swarmband.scenarios.schema import FormationSection
from swarmband.sim import EvenSpacing, FormationPlan, ParameterChange

#: The even mode's circulation for vehicles that ride the ring (cannot drive backwards),
#: and their backward spacing command as a share of it: they always move forward.
RIDE_CIRCULATION = 0.5
RIDE_REVERSE = 0.8
#: The share of the perimeter an even arc covers unless ``arc_fraction`` says.
ARC_FRACTION = 0.5


def plan(
    section: FormationSection, *, vehicles: Set[str], changes: tuple[ParameterChange, ...]
) -> FormationPlan:
    """The plan of the section, with the 'set' events' ``changes``; ``vehicles``: the
    swarm's vehicle models (whether the even mode's robots ride the ring)."""
    f = section
    return FormationPlan(
        base=f.formation(),
        stages={s.n_robots: f.read(s.overrides()) for s in f.stages},
        changes=changes,
        perp=f.perp,
        perp_until=f.perp_until,
        flow=1.0 if f.flow == "front" else -1.0,
        dR_avoid_fill=f.dR_avoid_fill,
        even=even_spacing(f, vehicles=vehicles),
    )


def even_spacing(section: FormationSection, *, vehicles: Set[str]) -> EvenSpacing | None:
    """The even-spacing settings (``spacing = "even"``, docs/spacing.md), None for the
    paper's.

    Vehicles that cannot drive backwards (unicycles, cars) ride the ring: a circulation of
    :data:`RIDE_CIRCULATION` with a backward spacing command of at most :data:`RIDE_REVERSE`
    of it, so that they always move forward. Holonomic robots and arcs (whose ends are
    fixed) do not circulate.
    """
    f = section
    if f.spacing != "even":
        return None
    arc = f.shape == "arc"
    rides = not arc and set(vehicles) != {"holonomic"}
    circ = f.circulation if f.circulation is not None else (RIDE_CIRCULATION if rides else 0.0)
    return EvenSpacing(
        neighbours=f.spacing_neighbours,
        gain=f.spacing_gain,
        circulation=circ,
        reverse=RIDE_REVERSE * circ if circ > 0 else EvenSpacing.reverse,
        arc_fraction=(ARC_FRACTION if f.arc_fraction is None else f.arc_fraction) if arc else None,
        clearance=f.clearance,
    )
