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
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry
from highway_env.envs.intersection_env import ConnectedLaneIntersectionEnv
from highway_env.vehicle.kinematics import Vehicle

ENV_ID = "erci/intersection-v2"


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

    def has_arrived(self, vehicle: Vehicle, exit_distance: float = 25) -> bool:
        start, end, _ = vehicle.lane_index
        return (start.startswith("il") and end == self.config["destination"]
                and vehicle.lane.local_coordinates(vehicle.position)[0] >= exit_distance)


def register_env() -> None:
    """Register ``erci/intersection-v2`` once per process (spawned workers call it again)."""
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point="erci.envs.intersection:DestinationIntersectionEnv")


register_env()
