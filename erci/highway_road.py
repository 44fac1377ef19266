"""highway-env's traffic decisions with each lane coordinate computed once per decision pass.

In every simulation sub-step ``Road.act`` lets each vehicle decide (IDM acceleration,
MOBIL lane changes), and each decision calls ``Road.neighbour_vehicles``, which projects
*every* vehicle onto the lane in question with ``lane.local_coordinates(position)``. The
same projections are recomputed for every deciding vehicle: O(N²) calls per sub-step, the
largest single cost of a highway step. :class:`MemoRoad` memoises
``local_coordinates`` for the length of one ``act`` pass, keyed on the lane and the
exact bytes of the position. The function is pure (the lane is fixed, the result depends
only on the position's values), so a cached result is the one the call would return, bit
for bit; nothing is cached across passes, and vehicles do not move inside one.
``tests/test_envs.py`` steps environments built with and without it and compares every
observation, reward and ending.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numpy as np
from highway_env.road.road import Road


def _memoised(fn: Callable[[np.ndarray], tuple[float, float]]) -> Callable[[Any], tuple[float, float]]:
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


class MemoRoad(Road):
    """``Road`` (or, through :func:`memo_class`, a subclass of it such as Intersection's
    ``RegulatedRoad``) whose ``act`` pass computes each (lane, position) projection once."""

    def act(self) -> None:
        lanes = self.network.lanes_list()
        for lane in lanes:  # an instance attribute shadows the class's method for the pass
            lane.local_coordinates = _memoised(type(lane).local_coordinates.__get__(lane))
        try:
            Road.act(self)  # only classes that do not override act are swapped (see _swap)
        finally:
            for lane in lanes:
                lane.__dict__.pop("local_coordinates", None)


_MEMO_CLASSES: dict[type, type] = {Road: MemoRoad}


def memo_class(cls: type) -> type:
    """The memoising version of a ``Road`` class: ``MemoRoad`` for ``Road`` itself, else a
    subclass with ``MemoRoad.act`` in front of ``cls``'s own (its other methods unchanged)."""
    if cls not in _MEMO_CLASSES:
        _MEMO_CLASSES[cls] = type(f"Memo{cls.__name__}", (cls,), {"act": MemoRoad.act,
                                                                  "__doc__": MemoRoad.__doc__})
    return _MEMO_CLASSES[cls]


def _swap(road: Any) -> None:
    cls = type(road)
    if isinstance(road, Road) and cls not in _MEMO_CLASSES.values() and cls.act is Road.act:
        road.__class__ = memo_class(cls)


def install(env: Any) -> None:
    """Make a highway-env environment's road (rebuilt at every reset) a :class:`MemoRoad`."""
    unwrapped = env.unwrapped
    unwrapped._reset = types.MethodType(_reset_then_swap, unwrapped)
    _swap(getattr(unwrapped, "road", None))


def _reset_then_swap(self: Any) -> None:
    type(self)._reset(self)
    _swap(self.road)
