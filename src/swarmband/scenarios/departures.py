"""What a scenario adds to the paper's equations, and how it reads the ambiguous ones.

``swarmband params NAME --json`` reports both: ``"reading"`` (how (25) and gamma are read,
docs/errata.md E1, E6, E18) and ``"departures"``, every term or rule the scenario adds to what
the paper prints, each with the key that sets it; empty where a scenario runs the paper's
equations alone (errata resolved). docs/reproduction.md says which experiment needs which.
"""

from __future__ import annotations

from swarmband.scenarios.schema import Scenario
from swarmband.sim.dispersion import DISPERSED

__all__ = ["departures", "reading"]


def reading(sc: Scenario) -> dict[str, str]:
    """``{"avoid": ..., "gamma": ...}``: the scenario's ``[formation] reading``."""
    r = sc.formation.reading
    return {"avoid": r.avoid, "gamma": r.gamma}


def departures(sc: Scenario) -> list[str]:
    """What the scenario adds to the paper's equations, one line each, key first."""
    f, c = sc.formation, sc.center
    out: list[str] = []
    moving = c.path != "fixed" or sc.convoy is not None
    if c.feedforward and moving:
        out.append(
            "center.feedforward: the centre's velocity added to every robot's command "
            "(Section VI-C proposes it as a remedy; (28) has no such term)"
        )
    if not f.perp:
        out.append("formation.perp = false: no N_perp band flow at all ((28) has it)")
    elif f.perp_until is not None and f.perp_until != DISPERSED:  # (the paper's own rule)
        out.append(
            f"formation.perp_until = {f.perp_until:g} s: N_perp switched off at a fixed time "
            "(Section V-A: once the robots are equally dispersed)"
        )
    if f.dR_avoid_fill is not None:
        out.append(
            f"formation.dR_avoid_fill = {f.dR_avoid_fill:g}: dR_avoid re-chosen as that share "
            "of the bound (29) for the members counted (the paper prints one dR_avoid)"
        )
    if f.spacing == "even":
        out.append(
            'formation.spacing = "even": swarmband\'s decentralised spacing term and contact '
            "guard added to the field (28) (docs/spacing.md)"
        )
    if sc.surfaces:
        out.append(
            f"surfaces: {len(sc.surfaces)} surfaces, each with its own robots (an extension: "
            "(5) weighs the fields of one surface; several are the paper's future work)"
        )
    if sc.convoy is not None:
        out.append(
            f"convoy: the ellipse fitted to the convoy's extent plus {sc.convoy.margin:g} m "
            "(Section V-C gives no rule)"
        )
    if sc.leader_follower is not None:
        out.append(
            "leader_follower: each follower pulled by the line field (30) of a circle of "
            f"R* = {sc.leader_follower.spacing:g} m around its predecessor (Section VI-B: it "
            "'stays at a minimum specified distance away', neither the rule nor the distance "
            "given)"
        )
    if any(o.radius > 0 for o in sc.obstacles):
        out.append(
            "obstacles: discs, S_avoid measured from their edge (the paper's obstacle is a point)"
        )
    if any(o.kappa is not None for o in sc.obstacles):
        out.append("obstacles.kappa: an obstacle's own kappa (Section IV-C: 'tuning kappa')")
    return out
