"""The vehicle adapter: what an agent needs of the vehicle it drives.

An agent reads its pose from the adapter, computes the field vector, and hands it back; the
adapter turns it into whatever the vehicle takes (speed and heading servos, a ROS 2 ``Twist``).
Two methods, so that a real vehicle plugs in with a few lines (docs/runtime.md)::

    class MyRover:
        def pose(self) -> Pose: ...            # GPS fix + heading + speed, now
        def command(self, u, dt) -> None: ...  # u: [2] field vector, world frame

:class:`SimulatedVehicle`, the built-in one, integrates the vehicle models of
:mod:`swarmband.dynamics` (the scenario's own, robot by robot), with the scenario's GPS noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from swarmband.dynamics import Fleet
from swarmband.errors import InvalidInput

if TYPE_CHECKING:
    from swarmband.sim import RunSpec

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Pose:
    """A vehicle's measured pose: position (m, the swarm's metric frame), heading (rad,
    counter-clockwise from +x) and speed (m/s)."""

    x: float
    y: float
    heading: float
    speed: float

    def array(self) -> Array:
        """``[4]`` ``(x, y, heading, speed)``, the simulator's state layout."""
        return np.array([self.x, self.y, self.heading, self.speed])


@runtime_checkable
class VehicleAdapter(Protocol):
    """The interface between an agent and its vehicle."""

    def pose(self) -> Pose:
        """The vehicle's pose now (a real vehicle: its latest GPS fix and compass)."""
        ...

    def command(self, u: Array, dt: float) -> None:
        """Drive with the field vector ``u`` ``[2]`` (world frame) for about ``dt`` seconds,
        until the next command. ``|u|`` is 1 or less away from obstacles; the vehicle's gain
        (m/s per unit) and speed limit turn it into a velocity (see
        :func:`desired_velocity`)."""
        ...


def desired_velocity(u: Array, gain: float, max_speed: float) -> Array:
    """``[2]`` the velocity a field vector asks for: ``gain * u``, scaled down to
    ``max_speed`` with its direction kept (the holonomic model; a real vehicle's adapter turns
    it into a speed and a heading)."""
    v = gain * np.asarray(u, dtype=np.float64)
    s = float(math.hypot(v[0], v[1]))
    out: Array = v * (max_speed / s) if s > max_speed > 0 else v
    return out


class SimulatedVehicle:
    """A vehicle of the scenario's fleet, integrated by :mod:`swarmband.dynamics`.

    Args:
        fleet: the scenario's fleet; robot ``robot`` of it is simulated.
        robot: the robot's index.
        start: ``[4]`` its start state ``(x, y, heading, speed)``.
        gps_sigma: standard deviation (m) of each position fix, per axis (0: exact).
        rng: the generator of the GPS noise.
    """

    def __init__(
        self,
        fleet: Fleet,
        robot: int,
        start: Array,
        gps_sigma: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not (0 <= robot < fleet.n):
            raise InvalidInput(f"robot = {robot} is not allowed: the fleet has {fleet.n}")
        self.fleet = Fleet([fleet.models[robot]], [fleet.robot_params(robot)])
        self.state = np.asarray(start, dtype=np.float64).reshape(1, 4).copy()
        if not np.all(np.isfinite(self.state)):
            raise InvalidInput("the start state must be finite")
        self.gps_sigma = float(gps_sigma)
        self.rng = rng if rng is not None else np.random.default_rng()

    def pose(self) -> Pose:
        x, y, h, v = (float(a) for a in self.state[0])
        if self.gps_sigma > 0:
            dx, dy = self.rng.normal(0.0, self.gps_sigma, 2)
            x, y = x + float(dx), y + float(dy)
        return Pose(x, y, h, v)

    def command(self, u: Array, dt: float) -> None:
        if dt <= 0:
            return
        self.state = self.fleet.step(self.state, np.reshape(u, (1, 2)), dt)

    def stop(self) -> None:
        """Stand still (a failed robot)."""
        self.state[0, 3] = 0.0


def load_adapter(target: str, spec: RunSpec, robot: int) -> VehicleAdapter:
    """The vehicle adapter named by ``target`` (``swarmband agent --adapter``), made for
    robot ``robot`` of the scenario ``spec``.

    ``target`` is ``MODULE:NAME`` (``MODULE`` importable, the current folder first, as
    ``python -m`` finds it) or ``FILE.py:NAME``. ``NAME`` (a class or a function) is called
    as ``NAME(spec=spec, robot=robot)`` and must return an object with ``pose()`` and
    ``command(u, dt)``, whose first ``pose()`` is a finite :class:`Pose`: all of it checked
    here, before the agent joins the swarm.

    Raises:
        InvalidInput (a ValueError): one line naming ``--adapter``, the target and what is
            wrong (a module that does not import, a missing name, a factory that fails or
            returns something else, a bad first pose).
    """
    import importlib
    import importlib.util
    import os
    import sys

    where, sep, name = target.rpartition(":")
    if not sep or not where or not name.isidentifier():
        raise InvalidInput(
            f"--adapter {target!r} is not allowed: must be MODULE:NAME or FILE.py:NAME "
            "(NAME a class or function called with spec= and robot=)"
        )
    try:
        if where.endswith(".py") or os.sep in where or "/" in where:
            path = os.path.abspath(where)
            if not os.path.isfile(path):
                raise InvalidInput(f"--adapter {target!r}: no file {path}")
            mod_name = "swarmband_adapter_" + os.path.splitext(os.path.basename(path))[0]
            spec_ = importlib.util.spec_from_file_location(mod_name, path)
            if spec_ is None or spec_.loader is None:
                raise InvalidInput(f"--adapter {target!r}: {path} is not a Python file")
            module = importlib.util.module_from_spec(spec_)
            sys.modules[mod_name] = module
            spec_.loader.exec_module(module)
        else:
            if "" not in sys.path and os.getcwd() not in sys.path:
                sys.path.insert(0, os.getcwd())  # as `python -m` would find it
            module = importlib.import_module(where)
    except InvalidInput:
        raise
    except Exception as err:  # the user's module: whatever it raises is its setup failing
        raise InvalidInput(
            f"--adapter {target!r}: importing {where} failed: {type(err).__name__}: {err}"
        ) from err
    factory = getattr(module, name, None)
    if not callable(factory):
        raise InvalidInput(f"--adapter {target!r}: {where} has no class or function {name}")
    try:
        vehicle = factory(spec=spec, robot=robot)
        if not isinstance(vehicle, VehicleAdapter):
            raise InvalidInput(
                f"--adapter {target!r}: {name}(spec=..., robot={robot}) returned "
                f"{type(vehicle).__name__}, which lacks pose() and command(u, dt)"
            )
        pose = vehicle.pose()
    except InvalidInput:
        raise
    except Exception as err:
        raise InvalidInput(
            f"--adapter {target!r}: {name} failed: {type(err).__name__}: {err}"
        ) from err
    if not isinstance(pose, Pose):
        raise InvalidInput(
            f"--adapter {target!r}: pose() returned {type(pose).__name__}, must be a "
            "swarmband.runtime.adapter.Pose"
        )
    if not np.all(np.isfinite(pose.array())):
        raise InvalidInput(f"--adapter {target!r}: the first pose() is not finite: {pose}")
    return vehicle
