"""highway-env's intersection-v2 with arrival meaning the configured destination.

highway-env's ``IntersectionEnv.has_arrived`` accepts any exit lane (``il* -> o*``) once
the vehicle is 25 m along it, and the lane is whichever lane is nearest to the vehicle.
With continuous steering the ego vehicle starts 4 m beside the exit lane of its own road
(``il0 -> o0``, the opposite direction), so a sharp steer "arrives" within one to three
steps: the episode ends terminated with the arrival reward without ever entering the
intersection. (With the discrete meta-actions the library was written for, the ego
follows its planned route and cannot do this; with continuous actions it has no route:
``BicycleVehicle`` has no ``plan_route_to``.) Here arrival requires the exit lane of the
configured destination, so reaching it means driving through the intersection.

Registered as ``erci/intersection-v2`` so a run's config names what it ran.

**No state leaks into the process.** highway-env's ``IntersectionEnv._make_vehicles`` sets
``DISTANCE_WANTED``, ``COMFORT_ACC_MAX`` and ``COMFORT_ACC_MIN`` on the class named by
``config["other_vehicles_type"]`` (``IDMVehicle``), i.e. on the class every other
environment's traffic uses too: once a process has built an Intersection, the traffic of
every Highway or Racetrack env it builds later drives differently (tests/test_envs.py
measured it: a later highway-fast-v0 episode's observations differ from a fresh process's).
A joblib or SLURM worker that runs an Intersection cell and then a Racetrack cell would
train the second on another environment. Here each Intersection uses a private subclass
of that class, which the library then sets instead; Intersection's own traffic is the same
(the same class attributes, set at the same moment), and nothing else changes.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry
from highway_env import utils
from highway_env.envs.intersection_env import ConnectedLaneIntersectionEnv
from highway_env.vehicle.kinematics import Vehicle

ENV_ID = "erci/intersection-v2"
_PREFIX = "_Intersection_"


def _private_name(path: str) -> str:
    """This module's attribute name for the subclass of the class at ``path`` (the full
    path, so that two libraries' classes of one name get two subclasses)."""
    return _PREFIX + path.replace(".", "_")


def _make_private(path: str) -> type:
    base = utils.class_from_path(path)
    name = _private_name(path)
    cls = type(name, (base,), {"__module__": __name__, "__qualname__": name,
                               "__doc__": f"{path} for erci/intersection-v2's traffic alone."})
    globals()[name] = cls
    return cls


def __getattr__(name: str) -> type:
    """A private subclass asked for by path (``utils.class_from_path``, unpickling) in a
    process that has not made it yet: make it (PEP 562)."""
    if name.startswith(_PREFIX):
        library = {_private_name(p): p for p in _KNOWN}.get(name)
        if library is not None:
            return _make_private(library)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_KNOWN = ["highway_env.vehicle.behavior.IDMVehicle"]  # highway-env's default other_vehicles_type


def private_vehicle_type(path: str) -> str:
    """The import path of a subclass of the vehicle class at ``path`` that belongs to this
    module, so that what the library sets on "the other vehicles' class" stays on
    Intersection's own traffic. Made once per process; importable by path in any process."""
    if path.startswith(f"{__name__}.{_PREFIX}"):
        return path
    name = _private_name(path)
    if name not in globals():
        if path not in _KNOWN:
            _KNOWN.append(path)
        _make_private(path)
    return f"{__name__}.{name}"


class DestinationIntersectionEnv(ConnectedLaneIntersectionEnv):
    """intersection-v2 whose arrival (reward, termination, info) means being at least
    ``exit_distance`` metres along the exit lane of ``config["destination"]``."""

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        super().__init__(config=config, render_mode=render_mode)
        dest = self.config["destination"]
        # highway-env draws a random destination per episode when it is None but keeps it
        # nowhere the arrival test could read, so a fixed one is required.
        if not (isinstance(dest, str) and dest in {"o1", "o2", "o3"}):
            raise ValueError(f"invalid config key 'env.highway_config.destination': {dest!r}; "
                             "erci/intersection-v2 needs one of 'o1' (left turn), 'o2' (straight), "
                             "'o3' (right turn)")

    def configure(self, config: dict) -> None:
        # highway-env configures before its first reset (which makes the traffic and sets
        # the class attributes) and on reset(options={"config": ...})
        super().configure(config)
        self.config["other_vehicles_type"] = private_vehicle_type(self.config["other_vehicles_type"])

    def has_arrived(self, vehicle: Vehicle, exit_distance: float = 25) -> bool:
        start, end, _ = vehicle.lane_index
        return (start.startswith("il") and end == self.config["destination"]
                and vehicle.lane.local_coordinates(vehicle.position)[0] >= exit_distance)


def register_env() -> None:
    """Register ``erci/intersection-v2`` once per process (spawned workers call it again)."""
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="erci.envs.intersection:DestinationIntersectionEnv")


register_env()
