"""highway-env's closest-lane search with lanes that cannot be the closest left out.

``RoadNetwork.get_closest_lane_index`` runs after every vehicle's every kinematic step
(``Vehicle.on_state_update``) and at every vehicle's construction: it computes
``lane.distance_with_heading(position, heading)`` for *every* lane of the network and
returns the first lane of least distance (``np.argmin``). Intersection has 20 lanes (and
its regulation's trajectory predictions step copies of the vehicles, each step one more
search), highway-v0 4. :class:`FastNetwork` computes the library's own distance only for
the lanes that can be the closest and returns the same index.

Why it is exact. For a straight or circular lane, highway-env's distance is
``|lateral| + max(s - length, 0) + max(-s, 0)`` (plus ``|angle|`` with a heading), and
this is at least the Euclidean distance from the position to the lane's centre line:
inside the lane's longitudinal range it is the distance to the centre-line point at ``s``;
beyond an end it is the distance to the centre line's point level with the position plus
the length along the centre line from there to the end (for an arc, the arc length, which
is at least the chord), so at least the distance to the end point (triangle inequality).
That is in turn at least the distance to the centre line's axis-aligned bounding box: a
lower bound ``lb`` per lane, from the position alone. The search computes the library's
distance ``d0`` of the lane of least ``lb`` first, then that of every lane whose bound does
not exceed ``d0`` by more than a margin (``1e-6`` m plus ``1e-9`` of the
coordinates' scale, many orders of magnitude above the rounding of either computation,
~1e-15 relative). Every lane left out then has a distance strictly greater than ``d0``,
so it can neither be the closest nor tie with it; among the lanes computed, the
first in network order of least distance is returned, as ``np.argmin`` does. Lanes of
any other class (sine, polyline, user classes), degenerate lanes, a position or heading
that is not finite, and a NaN distance all go to the library's own loop.

Lane geometry is fixed after construction in highway-env (nothing assigns a lane's
``start``, ``end``, ``center``, ``radius`` or phases later); the bounds are cached per
network and rebuilt when its set of lane objects changes (checked at every search, except
while a sped-up road steps its vehicles, when nothing can change it).
"""

from __future__ import annotations

import copy
import math
import weakref
from typing import Any

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, StraightLane
from highway_env.road.road import LaneIndex, RoadNetwork

_INF = math.inf
_PAD = 1e-6  # metres added to every bound (and to every comparison) against rounding
_REL = 1e-9  # relative margin, of the coordinates' magnitude


def _box(lane: AbstractLane) -> tuple[float, float, float, float] | None:
    """A padded axis-aligned box holding the lane's centre line, or None where the lane's
    class or parameters give no bound (the lane is then always computed)."""
    if type(lane) is StraightLane:
        start, end = np.asarray(lane.start, dtype=float), np.asarray(lane.end, dtype=float)
        if start.shape != (2,) or end.shape != (2,) or not (np.isfinite(start).all() and np.isfinite(end).all()):
            return None
        if not (math.isfinite(lane.length) and lane.length > 0):
            return None
        xs, ys = (float(start[0]), float(end[0])), (float(start[1]), float(end[1]))
    elif type(lane) is CircularLane:
        center = np.asarray(lane.center, dtype=float)
        r, a0, a1 = float(lane.radius), float(lane.start_phase), float(lane.end_phase)
        if center.shape != (2,) or not np.isfinite(center).all() or not all(map(math.isfinite, (r, a0, a1))):
            return None
        if not (r > 0 and math.isfinite(lane.length) and lane.length > 0):
            return None
        span = (a1 - a0) * lane.direction  # > 0: the arc runs from a0 over span radians
        angles = [a0, a1]
        for k in range(4):  # the circle's axis extremes the arc passes through
            theta = k * math.pi / 2
            t = ((theta - a0) * lane.direction) % (2 * math.pi)
            # near an end the extreme is (within rounding) that end: taking it in anyway
            # only widens the box
            if span >= 2 * math.pi - 1e-9 or t <= span + 1e-9 or t >= 2 * math.pi - 1e-9:
                angles.append(theta)
        cx, cy = float(center[0]), float(center[1])
        xs = tuple(cx + r * math.cos(a) for a in angles)
        ys = tuple(cy + r * math.sin(a) for a in angles)
    else:
        return None
    scale = max(map(abs, xs + ys))
    pad = _PAD + _REL * scale + 1e-12 * (float(lane.radius) if type(lane) is CircularLane else 0.0)
    return min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad


_BOXES: weakref.WeakKeyDictionary[AbstractLane, tuple[float, float, float, float] | None] = (
    weakref.WeakKeyDictionary())


def lane_box(lane: AbstractLane) -> tuple[float, float, float, float] | None:
    """:func:`_box`, cached per lane object (lane geometry is fixed after construction)."""
    try:
        return _BOXES[lane]
    except KeyError:
        box = _BOXES[lane] = _box(lane)
        return box


class _Bounds:
    """The network's lanes in the library's iteration order, their indexes and boxes."""

    def __init__(self, lanes: list[AbstractLane], indexes: list[LaneIndex]) -> None:
        self.lanes = lanes  # held, so their ids cannot be reused while cached
        self.key = tuple(map(id, lanes))
        self.indexes = indexes
        boxes = [lane_box(lane) for lane in lanes]
        # a lane without a bound is always computed: an infinite box has distance 0
        self.boxes = [b if b is not None else (-_INF, _INF, -_INF, _INF) for b in boxes]
        finite = [abs(c) for b in boxes if b is not None for c in b]
        self.scale = max(finite, default=0.0)


class FastNetwork(RoadNetwork):
    """``RoadNetwork`` whose ``get_closest_lane_index`` skips the lanes that cannot be the
    closest (module docstring), returning the library's index."""

    _bounds: _Bounds | None = None
    # set by erci.envs.highway.road.FastRoad while its vehicles step: nothing changes the
    # network then, so its lanes need not be listed again at every search
    _trusted: bool = False

    def _lane_bounds(self) -> _Bounds:
        if self._trusted and self._bounds is not None:
            return self._bounds
        lanes, indexes = [], []
        for _from, to_dict in self.graph.items():  # the library's order
            for _to, lanes_ in to_dict.items():
                for _id, lane in enumerate(lanes_):
                    lanes.append(lane)
                    indexes.append((_from, _to, _id))
        bounds = self._bounds
        if bounds is None or bounds.key != tuple(map(id, lanes)):
            bounds = self._bounds = _Bounds(lanes, indexes)
        return bounds

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None) -> LaneIndex:
        pos = np.asarray(position)
        if (pos.shape != (2,) or pos.dtype.kind != "f" or not np.isfinite(pos).all()
                or (heading is not None and not np.isfinite(heading))):
            return RoadNetwork.get_closest_lane_index(self, position, heading)
        bounds = self._lane_bounds()
        if not bounds.lanes:
            return RoadNetwork.get_closest_lane_index(self, position, heading)
        x, y = float(pos[0]), float(pos[1])
        lb2 = []
        for xmin, xmax, ymin, ymax in bounds.boxes:
            ex = xmin - x if x < xmin else (x - xmax if x > xmax else 0.0)
            ey = ymin - y if y < ymin else (y - ymax if y > ymax else 0.0)
            lb2.append(ex * ex + ey * ey)
        margin = _PAD + _REL * (abs(x) + abs(y) + bounds.scale)
        lanes = bounds.lanes
        # the lane of least bound first: usually the closest, and then its distance rules
        # out every other lane at once
        k0 = min(range(len(lanes)), key=lb2.__getitem__)
        d0 = lanes[k0].distance_with_heading(position, heading)
        if d0 != d0:  # NaN: np.argmin's answer depends on every lane, so let it decide
            return RoadNetwork.get_closest_lane_index(self, position, heading)
        cut = (d0 + margin) ** 2
        best_d, best_k = d0, k0
        for k, b in enumerate(lb2):
            if b > cut or k == k0:
                continue  # farther than lane k0: neither the closest nor tied with it
            d = lanes[k].distance_with_heading(position, heading)
            if d != d:
                return RoadNetwork.get_closest_lane_index(self, position, heading)
            if d < best_d or (d == best_d and k < best_k):  # np.argmin: the first of the least
                best_d, best_k = d, k
        return bounds.indexes[best_k]

    def __deepcopy__(self, memo: dict[int, Any]) -> FastNetwork:
        # the cache is left behind: a copy's lanes are new objects (its own cache is built
        # on its first search)
        result = type(self).__new__(type(self))
        memo[id(self)] = result
        for k, v in self.__dict__.items():
            if k not in ("_bounds", "_trusted"):
                setattr(result, k, copy.deepcopy(v, memo))
        return result


def swap(network: Any) -> None:
    """Make a plain ``RoadNetwork`` a :class:`FastNetwork` (subclasses are left alone: their
    search may differ)."""
    if type(network) is RoadNetwork:
        network.__class__ = FastNetwork
