"""highway-env's road simulation without its redundant work, the same numbers bit for bit.

A simulation sub-step is ``Road.act`` (each vehicle decides: IDM acceleration, MOBIL lane
changes, lateral control) then ``Road.step`` (kinematics, then collisions); Intersection's
``RegulatedRoad.step`` first resolves right of way every few sub-steps. Four things in them
repeat work whose result is already known, and :class:`FastRoad` does each once:

1. **Lane projections per decision pass.** Within one ``act`` pass no vehicle moves (the
   library's ``act`` methods store an action, a target lane or speed, never a position),
   yet the same ``lane.local_coordinates(position)`` is recomputed by every deciding
   vehicle. During the pass each lane's ``local_coordinates`` is memoised on the exact
   bytes of the position (a pure function: the cached result is the call's own).
2. **Neighbour search** (``Road.neighbour_vehicles``, several calls per vehicle and
   sub-step: IDM on the current and target lane, MOBIL per candidate lane). The library
   projects every vehicle onto the lane (and, with ``neighbour_vehicles_connected_lanes``,
   onto the next and previous lanes) and keeps the nearest ahead and behind. Here, once per
   pass and lane, each vehicle's projection and ``on_lane`` test are computed with the
   lane's own methods, and the vehicles on the lane are kept in the road's order; a query
   then runs the library's own comparisons over those vehicles only, in the same order, so
   it returns the same vehicles with the same tie-breaking (ahead: the last of the least
   ``s``; behind: the first of the greatest). Vehicles that are on none of the searched
   lanes are exactly those the library's loop skips with ``continue``; vehicles that a
   conservative bound puts off a lane (:func:`_could_be_on_lanes`) are not projected on it.
3. **Collision pairs** (``Road.step``: ``handle_collisions`` for every pair of vehicles and
   every vehicle-object pair). The library's own test begins with a spherical pre-check,
   ``|p_j - p_i| > (diag_i + diag_j) / 2 + speed_i * dt``, and a pair that passes it
   returns with no effect at all. All pairs are first bounded at once with numpy: a pair
   is left out only where its squared distance exceeds ``((diag_i + diag_j) / 2 +
   |speed_i| dt) * (1 + 1e-9) + 1e-6`` squared, which implies the library's pre-check
   fails it (the margins are orders of magnitude above the rounding of either computation,
   ~1e-16 relative; a NaN or infinite operand never leaves a pair out). Every other pair
   goes through the library's ``handle_collisions`` in the library's order (row by row,
   vehicles then objects), so impacts and crash flags are set the same way. Left out are
   only pairs whose first vehicle uses the library's ``handle_collisions`` and
   ``_is_colliding``.
4. **Right-of-way predictions** (``RegulatedRoad.enforce_road_rules``, Intersection): for
   each pair of vehicles it predicts both trajectories (``predict_trajectory_constant_speed``;
   the ego's deep-copies it with the road and steps it 11 times), so every vehicle's
   prediction is recomputed for every pair it is in. The rule pass writes only
   ``target_speed``, ``color``, ``is_yielding`` and ``yield_timer``, which no prediction
   of the library's vehicle classes reads, and its consumer ``is_conflict_possible`` does
   not modify a prediction, so each vehicle's prediction is computed once per pass; the
   ego's copy is stepped on the shared road instead of a deep copy of it
   (:func:`_predict_sharing_road`), and pairs whose predictions never come within the
   test's spherical pre-check distance are not tested (:func:`_far_pairs`).

Closest-lane searches are sped up too (erci/envs/highway/network.py). The library's code stays
selectable (``make_env(..., exact_speedups=False)``); ``tests/test_highway_speedups.py``
steps environments built both ways and compares every vehicle's trajectory, observations,
rewards, endings and infos bit for bit.
"""

from __future__ import annotations

import copy
import math
import types
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
from highway_env.road.lane import CircularLane, StraightLane
from highway_env.road.regulation import RegulatedRoad
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle, MDPVehicle
from highway_env.vehicle.dynamics import BicycleVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Landmark, RoadObject

from erci.envs.highway import network as highway_network

# ``act`` methods that move no vehicle (they set actions, targets, timers, routes): a pass
# whose vehicles all use one of them sees fixed positions
_STILL_ACTS = frozenset({Vehicle.act, ControlledVehicle.act, MDPVehicle.act, IDMVehicle.act})

# pairs below this many are checked by the library's loop: numpy's set-up costs more
_MIN_PAIRS = 8
_COLLISION_PAD = 1e-6  # metres
_COLLISION_REL = 1e-9


def _memoised(fn: Callable[[np.ndarray], tuple[float, float]]) -> Callable[[Any], tuple[float, float]]:
    """``fn`` (a lane's ``local_coordinates``) with its results kept per position value."""
    cache: dict[bytes, tuple[float, float]] = {}

    def local_coordinates(position: Any) -> tuple[float, float]:
        if not isinstance(position, np.ndarray) or position.dtype != np.float64:
            return fn(position)
        key = position.tobytes()
        out = cache.get(key)
        if out is None:
            out = cache[key] = fn(position)
        return out
    return local_coordinates


def _could_be_on_lanes(lanes: list[Any], pos: np.ndarray) -> dict[int, list[int] | None]:
    """For each lane (by id), the indexes of the positions that ``lane.on_lane(position,
    s, lat, margin=1)`` could accept, from a conservative approximation; None where no
    bound is known (every position is then projected). All lanes at once: one numpy
    expression per lane kind.

    ``on_lane`` needs ``|lat| <= width / 2 + 1`` and ``-VEHICLE_LENGTH <= s < length +
    VEHICLE_LENGTH``. On a straight lane ``s`` and ``lat`` are the position's offsets from
    ``start`` along ``direction`` and ``direction_lateral``: they are approximated here
    with numpy's elementwise arithmetic, within ~1e-16 of the coordinates' magnitude of
    the library's values, and a position is left out only where an approximation exceeds a
    limit by the margins of the collision bound. On a circular lane a position ``on_lane``
    accepts is within ``width / 2 + 1`` of a point of the centre line, or of the centre line
    continued by up to ``VEHICLE_LENGTH`` (the continuation's chord is no longer than its
    arc), so within ``width / 2 + 1 + VEHICLE_LENGTH`` of the centre line's box
    (erci/envs/highway/network.py). A NaN or infinite position is left out, as on_lane rejects it."""
    out: dict[int, list[int] | None] = {}
    straight, circle = [], []
    for lane in lanes:
        params = _ON_LANE_PARAMS.get(lane, _UNSET)
        if params is _UNSET:
            params = _ON_LANE_PARAMS[lane] = _on_lane_params(lane)
        if params is None:
            out[id(lane)] = None
        else:
            (straight if params[0] == "straight" else circle).append((lane, params[1:]))
    x, y = pos[None, :, 0], pos[None, :, 1]  # (1, vehicles), against (lanes, 1)
    if straight:
        sx, sy, d0, d1, n0, n1, half, lo, hi, rest = np.array([p for _, p in straight]).T[:, :, None]
        dx, dy = x - sx, y - sy
        s_, lat = dx * d0 + dy * d1, dx * n0 + dy * n1
        tol = _COLLISION_PAD + _COLLISION_REL * (np.abs(x) + np.abs(y) + rest)
        ok = (np.abs(lat) <= half + tol) & (s_ >= lo - tol) & (s_ < hi + tol)
        for (lane, _), row in zip(straight, ok, strict=True):
            out[id(lane)] = np.flatnonzero(row).tolist()
    if circle:
        xmin, xmax, ymin, ymax, reach = np.array([p for _, p in circle]).T[:, :, None]
        ex = np.maximum(np.maximum(xmin - x, x - xmax), 0.0)
        ey = np.maximum(np.maximum(ymin - y, y - ymax), 0.0)
        ok = ex * ex + ey * ey <= reach * reach
        for (lane, _), row in zip(circle, ok, strict=True):
            out[id(lane)] = np.flatnonzero(row).tolist()
    return out


_UNSET = object()
# per lane object: what _could_be_on_lanes needs (lane geometry is fixed after construction)
_ON_LANE_PARAMS: weakref.WeakKeyDictionary[Any, tuple[Any, ...] | None] = weakref.WeakKeyDictionary()


def _on_lane_params(lane: Any) -> tuple[Any, ...] | None:
    """The numbers :func:`_could_be_on_lanes` bounds a lane's ``on_lane`` with, or None."""
    kind = type(lane)
    if kind not in (StraightLane, CircularLane):
        return None
    half, vl = float(lane.width) / 2 + 1, float(lane.VEHICLE_LENGTH)
    if not (math.isfinite(half) and math.isfinite(vl)):
        return None
    if kind is StraightLane:
        start, d, n = (np.asarray(a, dtype=np.float64) for a in (lane.start, lane.direction, lane.direction_lateral))
        length = float(lane.length)
        if (start.shape != (2,) or d.shape != (2,) or n.shape != (2,) or not math.isfinite(length)
                or not (np.isfinite(start).all() and np.isfinite(d).all() and np.isfinite(n).all())):
            return None
        rest = float(np.abs(start).sum()) + abs(length)
        return ("straight", float(start[0]), float(start[1]), float(d[0]), float(d[1]), float(n[0]), float(n[1]),
                half, -vl, length + vl, rest)
    box = highway_network.lane_box(lane)
    if box is None:
        return None
    reach = (abs(half) + abs(vl)) * (1 + _COLLISION_REL) + _COLLISION_PAD
    return ("circle", *box, reach)


class _LaneTable:
    """One lane's view of the pass's vehicles: each one's longitudinal coordinate, and
    which are on the lane (the library's ``on_lane`` with ``margin=1``), in road order.
    Only the vehicles ``near`` lists (:func:`_could_be_on_lanes`; None: all) are projected."""

    __slots__ = ("s", "on")

    def __init__(self, lane: Any, entries: list[Any], near: list[int] | None) -> None:
        self.s: dict[int, Any] = {}
        on = []
        for i in (range(len(entries)) if near is None else near):
            v = entries[i]
            s_v, lat_v = lane.local_coordinates(v.position)
            self.s[id(v)] = s_v
            if lane.on_lane(v.position, s_v, lat_v, margin=1):
                on.append(i)
        self.on = frozenset(on)


class _Pass:
    """What one ``act`` pass has computed: lane tables and merged searches."""

    def __init__(self, road: Road, lanes: list[Any]) -> None:
        # the library's loop skips landmarks and the querying vehicle; landmarks are fixed
        self.entries = [v for v in road.vehicles + road.objects if not isinstance(v, Landmark)]
        try:
            pos: np.ndarray | None = np.array([v.position for v in self.entries], dtype=np.float64)
        except (TypeError, ValueError):
            pos = None
        self.pos = pos if pos is not None and pos.shape == (len(self.entries), 2) else None
        self.network_lanes = lanes
        self.near: dict[int, list[int] | None] | None = None  # the network's lanes, on first use
        self.tables: dict[int, _LaneTable] = {}
        self.merged: dict[tuple[int, ...], list[tuple[Any, Any, int]]] = {}
        self.searches: dict[Any, list[tuple[Any, Any]]] = {}
        self.lanes: list[Any] = []  # held, so the ids keyed on cannot be reused

    def _near(self, lane: Any) -> list[int] | None:
        if self.pos is None:
            return None
        if self.near is None:
            self.near = _could_be_on_lanes(self.network_lanes, self.pos)
        if id(lane) not in self.near:  # a lane outside the network's list
            return _could_be_on_lanes([lane], self.pos)[id(lane)]
        return self.near[id(lane)]

    def table(self, lane: Any) -> _LaneTable:
        t = self.tables.get(id(lane))
        if t is None:
            t = self.tables[id(lane)] = _LaneTable(lane, self.entries, self._near(lane))
            self.lanes.append(lane)
        return t

    def members(self, search: list[tuple[Any, Any]]) -> list[tuple[Any, Any, int]]:
        """(vehicle, s on the first searched lane it is on, that lane's position in
        ``search``) for every vehicle on one of them, in road order."""
        key = tuple(id(lane) for lane, _ in search)
        out = self.merged.get(key)
        if out is None:
            tables = [self.table(lane) for lane, _ in search]
            out = []
            for i, v in enumerate(self.entries):
                for k, t in enumerate(tables):
                    if i in t.on:
                        out.append((v, t.s[id(v)], k))
                        break  # the library stops at the first lane the vehicle is on
            self.merged[key] = out
        return out


class FastRoad(Road):
    """``Road`` computing its decision pass, neighbour searches and collision checks once
    (module docstring); through :func:`memo_class`, the same in front of a subclass."""

    _pass: _Pass | None = None

    def act(self) -> None:
        lanes = self.network.lanes_list()
        for lane in lanes:  # an instance attribute shadows the class's method for the pass
            lane.local_coordinates = _memoised(type(lane).local_coordinates.__get__(lane))
        still = all(type(v).act in _STILL_ACTS for v in self.vehicles)
        self._pass = _Pass(self, lanes) if still else None
        try:
            Road.act(self)
        finally:
            self._pass = None
            for lane in lanes:
                lane.__dict__.pop("local_coordinates", None)

    def _search(self, lane_index: LaneIndex, lane: Any) -> list[tuple[Any, Any]]:
        """The library's list of (lane, offset) searched for ``lane_index``."""
        lanes_offsets: list[tuple[Any, Any]] = [(lane, 0)]
        if self.neighbour_vehicles_connected_lanes:  # as Road.neighbour_vehicles builds it
            _from, _to, _id = lane_index
            for next_lanes in self.network.graph.get(_to, {}).values():
                if _id < len(next_lanes):
                    lanes_offsets.append((next_lanes[_id], lane.length))
                elif next_lanes:
                    lanes_offsets.append((next_lanes[0], lane.length))
            for to_dict in self.network.graph.values():
                if _from in to_dict:
                    prev_lanes = to_dict[_from]
                    if _id < len(prev_lanes):
                        prev_lane = prev_lanes[_id]
                    elif prev_lanes:
                        prev_lane = prev_lanes[0]
                    else:
                        continue
                    lanes_offsets.append((prev_lane, -prev_lane.length))
        return lanes_offsets

    def neighbour_vehicles(self, vehicle: Any, lane_index: LaneIndex = None) -> tuple[Any, Any]:
        p = self._pass
        if p is None:
            return Road.neighbour_vehicles(self, vehicle, lane_index)
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        own = p.table(lane).s.get(id(vehicle))
        s = own if own is not None else lane.local_coordinates(vehicle.position)[0]
        key = (tuple(lane_index), id(lane))
        search = p.searches.get(key)
        if search is None:
            search = p.searches[key] = self._search(lane_index, lane)
        s_front = s_rear = None
        v_front = v_rear = None
        for v, s_v, k in p.members(search):
            if v is vehicle:
                continue
            s_v += search[k][1]  # the library adds the lane's offset (0 on the lane itself)
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front = s_v
                v_front = v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear = s_v
                v_rear = v
        return v_front, v_rear

    def step(self, dt: float) -> None:
        network = self.network
        fast_network = isinstance(network, highway_network.FastNetwork)
        if fast_network:
            network._lane_bounds()  # listed once here: vehicles' steps do not change it
            network._trusted = True
        try:
            for vehicle in self.vehicles:
                vehicle.step(dt)
        finally:
            if fast_network:
                network._trusted = False
        self._handle_collisions(dt)

    def _handle_collisions(self, dt: float) -> None:
        """``Road.step``'s collision loop over the pairs the distance bound keeps."""
        vehicles, objects = self.vehicles, self.objects
        n = len(vehicles)
        others = vehicles + objects
        if n * (n - 1) // 2 + n * len(objects) < _MIN_PAIRS:
            for i, vehicle in enumerate(vehicles):
                for other in others[i + 1:n]:
                    vehicle.handle_collisions(other, dt)
                for other in objects:
                    vehicle.handle_collisions(other, dt)
            return
        try:
            pos = np.array([o.position for o in others], dtype=np.float64)
        except (TypeError, ValueError):
            pos = None
        if pos is None or pos.shape != (len(others), 2):  # not planar points: every pair is checked
            keep = np.ones((n, len(others)), dtype=bool)
        else:
            half = np.array([o.diagonal for o in others], dtype=np.float64) / 2
            reach = np.abs(np.array([v.speed for v in vehicles], dtype=np.float64) * dt)
            bound = (half[:n, None] + half[None, :] + reach[:, None]) * (1 + _COLLISION_REL) + _COLLISION_PAD
            dx = pos[:n, None, 0] - pos[None, :, 0]
            dy = pos[:n, None, 1] - pos[None, :, 1]
            keep = ~(dx * dx + dy * dy > bound * bound)  # NaN compares False: kept
            exact = np.array([type(v).handle_collisions is RoadObject.handle_collisions
                              and type(v)._is_colliding is RoadObject._is_colliding for v in vehicles])
            keep[~exact] = True
        keep &= np.arange(len(others))[None, :] > np.arange(n)[:, None]  # the library's pairs
        for i, j in zip(*np.nonzero(keep), strict=True):  # row-major: the library's order
            vehicles[i].handle_collisions(others[j], dt)


def _prediction(v: Any) -> Callable[[np.ndarray], Any] | None:
    """``v``'s prediction for the right-of-way pass, computed once per pass, or None where
    it might read what the pass writes (``target_speed``, ``color``, ``is_yielding``,
    ``yield_timer``): the library's own predictions only."""
    cls = type(v)
    if cls.predict_trajectory_constant_speed is ControlledVehicle.predict_trajectory_constant_speed:
        # reads the lane, position, route, speed and lane index
        return type(v).predict_trajectory_constant_speed.__get__(v)
    if cls in (Vehicle, BicycleVehicle):  # the library's stepping of a copy
        return types.MethodType(_predict_sharing_road, v)
    return None


def _predict_sharing_road(self: Any, times: np.ndarray) -> tuple[list[np.ndarray], list[float]]:
    """``Vehicle.predict_trajectory_constant_speed`` with the copy of the vehicle on the
    vehicle's own road instead of on a deep copy of the whole road (all its vehicles and
    its network). The copy's steps only read the road: its network's geometry
    (``get_closest_lane_index``, ``get_lane``) and ``record_history``; nothing in
    ``Vehicle.step`` or ``BicycleVehicle.step`` writes to the road, and the geometry of a
    copied network is the same numbers. The rest is the library's code line for line."""
    if self.prediction_type == "zero_steering":
        action = {"acceleration": 0.0, "steering": 0.0}
    elif self.prediction_type == "constant_steering":
        action = {"acceleration": 0.0, "steering": self.action["steering"]}
    else:
        raise ValueError("Unknown predition type")

    dt = np.diff(np.concatenate(([0.0], times)))

    positions = []
    headings = []
    v = copy.deepcopy(self, {id(self.road): self.road})
    v.act(action)
    for t in dt:
        v.step(t)
        positions.append(v.position.copy())
        headings.append(v.heading)
    return (positions, headings)


def _memo_prediction(fn: Callable[[np.ndarray], Any]) -> Callable[[np.ndarray], Any]:
    """``fn`` (a vehicle's bound prediction) with its result kept per ``times`` value."""
    cache: dict[tuple[Any, ...], Any] = {}

    def predict_trajectory_constant_speed(times: np.ndarray) -> Any:
        arr = np.asarray(times)
        key = (arr.dtype.str, arr.shape, arr.tobytes())
        out = cache.get(key)
        if out is None:
            out = cache[key] = fn(times)
        return out
    return predict_trajectory_constant_speed


# RegulatedRoad.is_conflict_possible's defaults, the arguments enforce_road_rules uses
_CONFLICT_HORIZON, _CONFLICT_STEP = 3, 0.25


def _far_pairs(vehicles: list[Any]) -> set[tuple[int, int]] | None:
    """Pairs ``(id(v1), id(v2))`` whose predicted positions stay, at every predicted time,
    farther apart than ``is_conflict_possible``'s spherical pre-check lets through
    (``|p2 - p1| > v1.LENGTH``), with the margins of the collision bound: for them the
    library's test ``continue``s at every time and returns None, and skipping the call
    changes nothing (predictions have no side effects). None where the predictions are
    not all arrays of planar points of one length."""
    times = np.arange(_CONFLICT_STEP, _CONFLICT_HORIZON, _CONFLICT_STEP)
    try:
        paths = np.array([np.asarray(v.predict_trajectory_constant_speed(times)[0], dtype=np.float64)
                          for v in vehicles])
        length = np.array([float(v.LENGTH) for v in vehicles])
    except (TypeError, ValueError):
        return None
    if paths.ndim != 3 or paths.shape[2] != 2:
        return None
    d = paths[:, None, :, :] - paths[None, :, :, :]
    d2 = (d * d).sum(axis=-1)  # (i, j, time)
    bound = (np.abs(length) * (1 + _COLLISION_REL) + _COLLISION_PAD)[:, None, None]
    far = (d2 > bound * bound).all(axis=-1)  # a NaN distance is not "far"
    ids = [id(v) for v in vehicles]
    return {(ids[i], ids[j]) for i, j in zip(*np.nonzero(far), strict=True) if i < j}


def _enforce_road_rules(self: Any) -> None:
    """``RegulatedRoad.enforce_road_rules`` with each vehicle's prediction computed once and
    the pairs that cannot conflict (:func:`_far_pairs`) not tested."""
    memoised = []
    for v in self.vehicles:
        fn = _prediction(v)
        if fn is not None:  # an instance attribute shadows the class's method for the pass
            v.predict_trajectory_constant_speed = _memo_prediction(fn)
            memoised.append(v)
    far = _far_pairs(self.vehicles) if len(memoised) == len(self.vehicles) else None
    if far:
        def is_conflict_possible(v1: Any, v2: Any, horizon: int = 3, step: float = 0.25) -> Any:
            if horizon == _CONFLICT_HORIZON and step == _CONFLICT_STEP and (id(v1), id(v2)) in far:
                return None  # what the library's test returns for such a pair
            return RegulatedRoad.is_conflict_possible(v1, v2, horizon, step)
        self.is_conflict_possible = is_conflict_possible
    try:
        RegulatedRoad.enforce_road_rules(self)
    finally:
        self.__dict__.pop("is_conflict_possible", None)
        for v in memoised:
            v.__dict__.pop("predict_trajectory_constant_speed", None)


_FAST_CLASSES: dict[type, type] = {Road: FastRoad}


def memo_class(cls: type) -> type:
    """The sped-up version of a ``Road`` class: :class:`FastRoad` for ``Road`` itself, else
    ``cls`` in front of ``FastRoad`` (so ``cls``'s own methods, and their ``super()`` calls,
    reach FastRoad's versions of Road's), plus the memoised right-of-way pass where ``cls``
    uses RegulatedRoad's."""
    if cls not in _FAST_CLASSES:
        attrs: dict[str, Any] = {"__doc__": FastRoad.__doc__}
        if (issubclass(cls, RegulatedRoad) and cls.enforce_road_rules is RegulatedRoad.enforce_road_rules
                and cls.is_conflict_possible is RegulatedRoad.is_conflict_possible):
            attrs["enforce_road_rules"] = _enforce_road_rules
        _FAST_CLASSES[cls] = type(f"Fast{cls.__name__}", (cls, FastRoad), attrs)
    return _FAST_CLASSES[cls]


def _swap(road: Any) -> None:
    if isinstance(road, Road) and type(road) not in _FAST_CLASSES.values():
        road.__class__ = memo_class(type(road))
        highway_network.swap(road.network)


def install(env: Any) -> None:
    """Make a highway-env environment's road (rebuilt at every reset) a sped-up one, from
    its construction on (Intersection simulates traffic inside its reset)."""
    unwrapped = env.unwrapped
    # bound to the instance (not closures over it): a deep copy of the environment
    # rebinds them to the copy
    for name, method in (("_make_road", _make_road_then_swap), ("_create_road", _create_road_then_swap)):
        if callable(getattr(type(unwrapped), name, None)):
            setattr(unwrapped, name, types.MethodType(method, unwrapped))
    unwrapped._reset = types.MethodType(_reset_then_swap, unwrapped)
    _swap(getattr(unwrapped, "road", None))


def _make_road_then_swap(self: Any) -> None:
    type(self)._make_road(self)
    _swap(self.road)


def _create_road_then_swap(self: Any) -> None:
    type(self)._create_road(self)
    _swap(self.road)


def _reset_then_swap(self: Any) -> None:
    type(self)._reset(self)  # a road built elsewhere than in _make_road/_create_road
    _swap(self.road)
