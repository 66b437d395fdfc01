"""Several surfaces summed, (5): a formation made of two or more ellipses.

Equation (5) writes the controller as ``V = sum_i w_i(x, y, t) V_i(x, y, t)``: a weighted sum of
fields. With several surfaces, each surface k brings its own formation field V_k of (23) (and
its own band and dR_avoid), and the weights are the surfaces' memberships: ``w_k(i) = 1`` for
the surface robot i belongs to, 0 for the others. A robot needs only its own id and the
surfaces' parameters, so the controller stays decentralised.

Why not equal weights: the attraction of (23) points at each surface's own band, so two
concentric rings summed with ``w_k = 1`` pull every robot to a point between them where the
inward pull of the outer ring cancels the outward push of the inner one, on neither band
(``tests/test_surfaces.py`` measures it).

Each surface is a :class:`Formation` placed in the swarm's formation frame: its ``center`` is
its offset from the swarm's centre along the frame's axes (metres) and its ``heading`` its turn
from the swarm's heading (radians), so the surfaces move and turn with the centre path.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import FieldParams, from_formation_frame
from swarmband.fields._types import ArrayLike
from swarmband.formations.formation import Formation

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class Surfaces:
    """K surfaces and which one each of the n robots follows.

    Attributes:
        formations: ``K`` formations, each placed in the swarm's frame (``center``: offset in
            metres, ``heading``: turn in radians); not ``leader_follower_line``.
        which: ``[n]`` the surface of each robot, in ``0 .. K - 1``; every surface has a robot.

    Raises:
        InvalidInput (a ValueError): no surface, a leader-follower line, or a ``which`` that
            is not a ``[n]`` integer array naming every surface and only those.
    """

    formations: tuple[Formation, ...]
    which: IntArray

    def __post_init__(self) -> None:
        k = len(self.formations)
        if k < 1:
            raise InvalidInput("surfaces: at least one surface is needed")
        for i, f in enumerate(self.formations):
            if not isinstance(f, Formation):
                raise InvalidInput(f"surfaces.{i}: must be a Formation, got {type(f).__name__}")
            if f.shape == "leader_follower_line":
                raise InvalidInput(
                    f"surfaces.{i}.shape = 'leader_follower_line' is not allowed: must be "
                    "ellipse, circle, arc or line"
                )
        w = np.asarray(self.which)
        if w.ndim != 1 or w.size < 1 or not np.issubdtype(w.dtype, np.integer):
            raise InvalidInput(
                f"surfaces.which must be a [n] integer array (n >= 1), got shape {list(w.shape)} "
                f"of {w.dtype}"
            )
        if w.min() < 0 or w.max() >= k:
            raise InvalidInput(
                f"surfaces.which must lie in 0..{k - 1}, got {int(w.min())}..{int(w.max())}"
            )
        counts = np.bincount(w, minlength=k)
        if np.any(counts == 0):
            raise InvalidInput(f"surfaces.{int(np.argmin(counts))}: no robot follows it")
        w = w.astype(np.intp)
        w.setflags(write=False)
        object.__setattr__(self, "which", w)

    @classmethod
    def from_counts(cls, formations: Sequence[Formation], counts: Sequence[int]) -> Surfaces:
        """The first ``counts[0]`` robots follow ``formations[0]``, the next ``counts[1]`` the
        second, and so on."""
        if len(counts) != len(formations):
            raise InvalidInput(
                f"surfaces: {len(counts)} robot counts for {len(formations)} surfaces"
            )
        if any(int(c) < 1 for c in counts):
            raise InvalidInput(f"surfaces: robot counts {list(counts)} must each be >= 1")
        which = np.repeat(np.arange(len(counts)), np.asarray(counts, dtype=np.intp))
        return cls(tuple(formations), which)

    @property
    def n(self) -> int:
        """How many robots the surfaces are for."""
        return int(self.which.shape[0])

    @property
    def k(self) -> int:
        """How many surfaces."""
        return len(self.formations)

    def counts(self) -> list[int]:
        """How many robots follow each surface."""
        return [int(c) for c in np.bincount(self.which, minlength=self.k)]

    def members(self, k: int) -> IntArray:
        """The ids of the robots that follow surface k."""
        return np.flatnonzero(self.which == k)

    def placed(self, k: int, center: ArrayLike, heading: float) -> Formation:
        """Surface k in the world, for a swarm centre ``[2]`` and heading (radians)."""
        f = self.formations[k]
        x, y = from_formation_frame(f.center, center, heading)
        return f.replace(center=(float(x), float(y)), heading=float(heading + f.heading))

    def steer(
        self, center: ArrayLike, heading: ArrayLike, which: IntArray | None = None
    ) -> tuple[FieldParams, Array, Array, npt.NDArray[np.bool_]]:
        """What each robot steers to, (5) with membership weights.

        Args:
            center: the swarm's centre, ``[2]``, or ``[n, 2]`` where each robot has its own
                picture of it (the centre over the radio).
            heading: the swarm's heading, scalar or ``[n]`` (radians).
            which: ``[n]`` the surface of each robot steered; default :attr:`which` (some of
                the robots: those one robot hears).

        Returns:
            ``(fp, centers [n, 2], headings [n], line [n])``: the constants of each robot's
            surface as ``[n]`` arrays, and that surface's centre, heading and line flag.
        """
        w = self.which if which is None else which
        n = w.shape[0]
        c = np.broadcast_to(np.asarray(center, dtype=np.float64), (n, 2))
        h = np.broadcast_to(np.asarray(heading, dtype=np.float64), (n,))
        off = np.array([f.center for f in self.formations], dtype=np.float64)[w]
        turn = np.array([f.heading for f in self.formations], dtype=np.float64)[w]
        centers = from_formation_frame(off, c, h)
        cols = list(zip(*(f.field_params() for f in self.formations), strict=True))
        fp = FieldParams(*(np.asarray(col, dtype=np.float64)[w] for col in cols))
        line = np.array([f.is_line for f in self.formations], dtype=bool)[w]
        return fp, centers, h + turn, line

    # -- a plain description, for run folders ----------------------------------------

    def to_json(self) -> str:
        """A JSON text that :meth:`from_json` reads back."""
        return json.dumps(
            {
                "formations": [f.model_dump(mode="json") for f in self.formations],
                "which": self.which.tolist(),
            }
        )

    @classmethod
    def from_json(cls, text: str | dict[str, Any]) -> Surfaces:
        """The surfaces written by :meth:`to_json` (a JSON text or its parsed dict)."""
        try:
            d = json.loads(text) if isinstance(text, str) else text
            forms = tuple(Formation.model_validate(f) for f in d["formations"])
            which = np.asarray(d["which"], dtype=np.intp)
        except (ValueError, KeyError, TypeError) as err:
            raise InvalidInput(f"surfaces: malformed description ({err})") from None
        return cls(forms, which)
