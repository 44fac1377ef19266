"""highway-env's kinematics and occupancy-grid observations without pandas, bit for bit
the same numbers.

``KinematicObservation.observe`` builds a pandas DataFrame from the vehicles' feature
dicts, normalises and clips it column by column and converts it back to an array: about
3.4 ms per step on this project's machine, 18 % of a highway-fast-v0 step, where the
numbers themselves take 0.2 ms. :class:`ArrayKinematicObservation` computes the same
float64 values with the same operations in the same order (highway-env's ``lmap``, then
``np.clip``) on an array, then the same float32 cast, and draws the "shuffled" order from
the environment's generator exactly as the library does. Everything else (which vehicles
are observed, in which order, their features) is the library's own code.
``tests/test_envs.py`` steps an environment built both ways with the same actions and
checks every observation, reward and ending equal.

:class:`ArrayOccupancyGridObservation` (Racetrack's observation) does the same for
``OccupancyGridObservation``, whose cost is its road layer: for every lane, waypoints every
grid step over +-100 m around the observer, each converted to a cell one at a time
(``lane.position``, then ``pos_to_index``: 1200 conversions, 97 % of a Racetrack step).
Here each lane's waypoints are converted at once with numpy's elementwise arithmetic,
which approximates the library's cell coordinate (before ``floor``) within ~1e-13 cells;
a waypoint is converted by the library's own ``lane.position`` and ``pos_to_index``
wherever its approximate coordinate lies within 1e-6 cells of a cell boundary or is not
finite. Away from a boundary the floor of both is the same integer, so the set of cells
marked on the road, hence the grid, is the library's. Lanes other than straight and
circular ones go through the library's loop.

Only an observation of exactly highway-env's class is replaced (not a subclass, whose
``observe`` may differ); highway-env rebuilds the observation at every reset, so
:func:`install` hooks its ``define_spaces``.
"""

from __future__ import annotations

import types
from typing import Any

import numpy as np
import pandas as pd
from highway_env import utils
from highway_env.envs.common.observation import KinematicObservation, OccupancyGridObservation
from highway_env.road.lane import CircularLane, StraightLane


class ArrayKinematicObservation(KinematicObservation):
    """``KinematicObservation`` with ``observe`` computed on an array instead of a DataFrame."""

    def observe(self) -> np.ndarray:
        if not self.env.road:
            return np.zeros(self.space().shape)
        ego = self.observer_vehicle
        rows = [ego.to_dict()]
        close = self.env.road.close_objects_to(ego, self.env.PERCEPTION_DISTANCE, count=self.vehicles_count - 1,
                                               see_behind=self.see_behind, sort=self.order == "sorted",
                                               vehicles_only=not self.include_obstacles)
        if close:
            origin = ego if not self.absolute else None
            rows += [v.to_dict(origin, observe_intentions=self.observe_intentions)
                     for v in close[-self.vehicles_count + 1:]]
        # a feature an object lacks (obstacles have no heading or lane offsets) is NaN, as
        # pandas makes it when it aligns the records
        obs = np.array([[row.get(f, np.nan) for f in self.features] for row in rows], dtype=np.float64)
        if self.normalize:
            if not self.features_range:
                # the library derives the default ranges from the road on first use
                self.normalize_obs(pd.DataFrame(columns=self.features))
            for j, feature in enumerate(self.features):
                if feature in self.features_range:
                    lo, hi = self.features_range[feature]
                    obs[:, j] = utils.lmap(obs[:, j], [lo, hi], [-1, 1])
                    if self.clip:
                        obs[:, j] = np.clip(obs[:, j], -1, 1)
        if obs.shape[0] < self.vehicles_count:
            obs = np.vstack([obs, np.zeros((self.vehicles_count - obs.shape[0], len(self.features)))])
        if self.order == "shuffled":
            self.env.np_random.shuffle(obs[1:])
        return obs.astype(self.space().dtype)


_CELL_TOL = 1e-6  # cells: far above the ~1e-13 the approximation can be off by
_CELL_REL = 1e-9  # of the coordinates' magnitude (in cells), for grids of tiny steps


class ArrayOccupancyGridObservation(OccupancyGridObservation):
    """``OccupancyGridObservation`` with ``observe`` computed without pandas and its road
    layer a lane at a time (module docstring)."""

    def observe(self) -> np.ndarray:
        if not self.env.road:
            return np.zeros(self.space().shape)
        if self.absolute:
            raise NotImplementedError()
        records = [v.to_dict(self.observer_vehicle) for v in self.env.road.vehicles]
        if any(r.keys() != records[0].keys() for r in records):
            # pandas would align differing records with NaN: left to the library
            return OccupancyGridObservation.observe(self)
        self.grid.fill(np.nan)
        keys = list(records[0]) if records else []
        if not self.features_range:  # normalize's only effect on no rows: the default ranges
            self.normalize(pd.DataFrame(columns=keys))
        try:  # the DataFrame's values: its rows are float64 when every column is numeric
            table = np.array([[float(r[k]) for k in keys] for r in records], dtype=np.float64)
        except (TypeError, ValueError):
            return OccupancyGridObservation.observe(self)
        table = table.reshape(len(records), len(keys))
        col = {k: j for j, k in enumerate(keys)}
        for feature, f_range in self.features_range.items():
            if feature in col:
                table[:, col[feature]] = utils.lmap(table[:, col[feature]], [f_range[0], f_range[1]], [-1, 1])
        for layer, feature in enumerate(self.features):
            if feature in col:  # a vehicle feature
                for row in table[::-1]:
                    x, y = row[col["x"]], row[col["y"]]
                    if "x" in self.features_range:
                        x = utils.lmap(x, [-1, 1], [self.features_range["x"][0], self.features_range["x"][1]])
                    if "y" in self.features_range:
                        y = utils.lmap(y, [-1, 1], [self.features_range["y"][0], self.features_range["y"][1]])
                    cell = self.pos_to_index((x, y), relative=not self.absolute)
                    if 0 <= cell[0] < self.grid.shape[-2] and 0 <= cell[1] < self.grid.shape[-1]:
                        self.grid[layer, cell[0], cell[1]] = row[col[feature]]
            elif feature == "on_road":
                self.fill_road_layer_by_lanes(layer)
        obs = self.grid
        if self.clip:
            obs = np.clip(obs, -1, 1)
        if self.as_image:
            obs = ((np.clip(obs, -1, 1) + 1) / 2 * 255).astype(np.uint8)
        return np.nan_to_num(obs).astype(self.space().dtype)

    def fill_road_layer_by_lanes(self, layer_index: int, lane_perception_distance: float = 100) -> None:
        """The library's road layer: the cells of every lane's waypoints set to 1."""
        lane_waypoints_spacing = np.amin(self.grid_step)
        observer = self.observer_vehicle
        # the library's rotation, from the same calls on the same heading
        c, s = np.cos(observer.heading), np.sin(observer.heading)
        rows, cols = self.grid.shape[-2], self.grid.shape[-1]
        for to_dict in self.env.road.network.graph.values():  # the library's lane order
            for lanes in to_dict.values():
                for lane in lanes:
                    origin, _ = lane.local_coordinates(observer.position)
                    waypoints = np.arange(origin - lane_perception_distance, origin + lane_perception_distance,
                                          lane_waypoints_spacing).clip(0, lane.length)
                    cells = self._cells(lane, waypoints, observer, c, s)
                    for i, j in cells:
                        if 0 <= i < rows and 0 <= j < cols:
                            self.grid[layer_index, i, j] = 1

    def _cells(self, lane: Any, waypoints: np.ndarray, observer: Any, c: Any, s: Any) -> set[tuple[int, int]]:
        """The cells ``pos_to_index(lane.position(w, 0))`` gives for the waypoints ``w``."""
        def exact(w: Any) -> tuple[int, int]:
            return self.pos_to_index(lane.position(w, 0))
        if type(lane) is StraightLane:
            start, d = np.asarray(lane.start, dtype=np.float64), np.asarray(lane.direction, dtype=np.float64)
            px, py = start[0] + waypoints * d[0], start[1] + waypoints * d[1]
        elif type(lane) is CircularLane:
            center = np.asarray(lane.center, dtype=np.float64)
            phi = lane.direction * waypoints / lane.radius + lane.start_phase
            px, py = center[0] + lane.radius * np.cos(phi), center[1] + lane.radius * np.sin(phi)
        else:
            return {exact(w) for w in waypoints}
        if not self.align_to_vehicle_axes:
            c, s = 1.0, 0.0
        (ox, oy), (gx, gy), (sx, sy) = observer.position, self.grid_size[:, 0], self.grid_step
        rx, ry = px - ox, py - oy
        u = (c * rx + s * ry - gx) / sx
        v = (-s * rx + c * ry - gy) / sy
        fu, fv = np.floor(u), np.floor(v)
        # the approximation's error grows with the coordinates' magnitude (relative ~1e-16)
        mag = np.abs(px) + np.abs(py) + (abs(ox) + abs(oy) + abs(gx) + abs(gy))
        tu, tv = _CELL_TOL + _CELL_REL * mag / abs(sx), _CELL_TOL + _CELL_REL * mag / abs(sy)
        # within the tolerance of a boundary (or not finite), the floor may differ from the
        # library's: those waypoints are converted the library's way
        near = ~((u - fu > tu) & (fu + 1 - u > tu) & (v - fv > tv) & (fv + 1 - v > tv))
        cells = {(int(i), int(j)) for i, j in zip(fu[~near], fv[~near], strict=True)}
        cells.update(exact(w) for w in waypoints[near])
        return cells


def _swap(observation: Any) -> None:
    if type(observation) is KinematicObservation:
        observation.__class__ = ArrayKinematicObservation
    elif type(observation) is OccupancyGridObservation:
        observation.__class__ = ArrayOccupancyGridObservation


def install(env: Any) -> None:
    """Make a highway-env environment (its ``unwrapped``) use :class:`ArrayKinematicObservation`
    or :class:`ArrayOccupancyGridObservation` now and after every reset."""
    unwrapped = env.unwrapped
    # a method bound to the instance (not a closure over it): highway-env deep-copies
    # environments (planners, simplify()), and a copy must rebuild its own spaces
    unwrapped.define_spaces = types.MethodType(_define_spaces_then_swap, unwrapped)
    _swap(unwrapped.observation_type)


def _define_spaces_then_swap(self: Any) -> None:
    type(self).define_spaces(self)
    _swap(self.observation_type)
