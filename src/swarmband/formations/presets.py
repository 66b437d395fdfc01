"""The paper's parameter tables as named presets (Tables II, III and IV)."""

from __future__ import annotations

from dataclasses import dataclass

from swarmband.errors import UnknownName
from swarmband.formations.formation import Formation


@dataclass(frozen=True)
class Preset:
    """A named formation from the paper, with the swarm size it was used for."""

    name: str
    description: str
    formation: Formation
    n_robots: int
    source: str
    after: Formation | None = None  # the second row of a two-stage table (Table III)
    n_robots_after: int | None = None


def _f(
    shape: str, R: float, kappa: float, gamma: float, dRi: float, dRo: float, dRa: float, eps: float
) -> Formation:
    return Formation.model_validate(
        dict(
            shape=shape,
            R_star=R,
            kappa=kappa,
            gamma=gamma,
            dR_in=dRi,
            dR_out=dRo,
            dR_avoid=dRa,
            epsilon=eps,
        )
    )


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "paper-ellipse",
            "Table II ellipse: 10 robots, R* = 24 m, gamma = 0.5",
            _f("ellipse", 24, 1, 0.5, 2, 2, 4.4, 0.001),
            10,
            "Table II",
        ),
        Preset(
            "paper-circle",
            "Table II circle: 10 robots, R* = 12 m",
            _f("circle", 12, 1, 1.0, 2, 2, 3, 0.001),
            10,
            "Table II",
        ),
        Preset(
            "paper-arc",
            "Table II arc: 10 robots on the front of a circle of R* = 100 m",
            _f("arc", 100, 1, 1.0, 2, 2, 6, 0.001),
            10,
            "Table II",
        ),
        Preset(
            "paper-influx",
            "Table III: 5 robots at R* = 12 m, 10 after the influx at R* = 24 m",
            _f("ellipse", 12, 1, 0.5, 2, 2, 4.4, 0.001),
            5,
            "Table III",
            after=_f("ellipse", 24, 1, 0.5, 2, 2, 4.4, 0.001),
            n_robots_after=10,
        ),
        Preset(
            "field-ellipse",
            "Table IV ellipse: 4 Ackermann UGVs, R* = 7 m",
            _f("ellipse", 7, 1, 1.0, 4, 4, 5, 0.001),
            4,
            "Table IV",
        ),
        Preset(
            "field-line",
            "Table IV line: 3 UGVs, leader-follower, alpha robot at R* = 3 m",
            _f("leader_follower_line", 3, 1, 1.0, 1, 1, 5, 0.001),
            3,
            "Table IV",
        ),
    )
}


def get_preset(name: str) -> Preset:
    """The preset of that name: a formation of the paper's Tables II, III and IV.

    The built-in scenarios (``swarmband list``) are more than a formation (surfaces, stages,
    a convoy that reshapes it, the fleet, the run): :func:`swarmband.simulate` and
    ``swarmband run`` take every one of them, and
    ``swarmband.scenarios.load(NAME).scenario.formation.formation()`` is the formation of
    one; this function has the paper's tables alone.

    Raises:
        UnknownName (a KeyError and an InvalidInput): an unknown name; the message lists
            the presets and says where the built-in scenarios are.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise UnknownName(
            f"unknown formation {name!r}; the presets are the paper's tables: "
            f"{', '.join(PRESETS)}. A built-in scenario (swarmband list) runs with "
            "swarmband.simulate(NAME) or `swarmband run NAME`, and "
            "swarmband.scenarios.load(NAME).scenario.formation.formation() is its formation"
        ) from None
