"""Where along the strand a point lies: the coordinate along it, the distance from the nearer end,
the strand length and the mid-strand station (m)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["strand_coordinate", "end_distance", "strand_length", "mid_station", "is_straight"]


def is_straight(info: dict[str, Any]) -> bool:
    return (info.get("placement") or {}).get("kind", "straight") == "straight"


def strand_coordinate(x: np.ndarray, info: dict[str, Any]) -> np.ndarray:
    """A monotone coordinate (m) along the strand: the axis for straight strands; for a sheave the
    arc length at the pitch radius of the angle about the sheave axis (from end0's side)."""
    pl = info.get("placement", {})
    e0 = info["ends"]["end0"]
    if pl.get("kind") == "sheave" and pl.get("sheave_center_m") is not None:
        c = np.asarray(pl["sheave_center_m"], float)
        ax = np.asarray(pl["sheave_axis"], float)
        ax /= np.linalg.norm(ax)
        r0 = np.asarray(e0["point_m"], float) - c
        r0 -= (r0 @ ax) * ax
        r0 /= np.linalg.norm(r0)
        r1 = np.cross(ax, r0)
        v = x - c
        ang = np.arctan2(v @ r1, v @ r0)
        t1 = np.asarray(info["ends"]["end1"]["point_m"], float) - c
        if float(np.arctan2(t1 @ r1, t1 @ r0)) < 0:
            ang = -ang
        ang = np.mod(ang + 0.5 * np.pi, 2 * np.pi) - 0.5 * np.pi
        return ang * float(pl.get("pitch_radius_m") or np.linalg.norm(info["ends"]["end0"]["point_m"]))
    a = -np.asarray(e0["axis"], float)
    return (x - np.asarray(e0["point_m"], float)) @ a


def end_distance(x: np.ndarray, info: dict[str, Any]) -> np.ndarray:
    """Distance (m) of points from the nearer end plane (inward)."""
    d = []
    for e in ("end0", "end1"):
        p = np.asarray(info["ends"][e]["point_m"], float)
        a = np.asarray(info["ends"][e]["axis"], float)
        d.append((p - x) @ a)
    return np.minimum(*d)


def strand_length(info: dict[str, Any]) -> float:
    """Length (m) of the strand axis: end to end, or tangents plus the wrapped arc on a sheave."""
    pl = info.get("placement", {})
    if pl.get("kind") == "sheave":
        R = float(pl.get("pitch_radius_m") or 0.5 * pl["sheave_pitch_diameter_m"])
        return 2 * float(pl["tangent_length_m"]) + float(pl["wrap_angle_rad"]) * R
    p0 = np.asarray(info["ends"]["end0"]["point_m"], float)
    p1 = np.asarray(info["ends"]["end1"]["point_m"], float)
    return float(np.linalg.norm(p1 - p0))


def mid_station(info: dict[str, Any]) -> float:
    """The strand coordinate (m) of mid-strand: half the length, or on a sheave the middle between
    the two end centres."""
    if is_straight(info):
        return 0.5 * strand_length(info)
    ends = np.array([info["ends"]["end0"]["point_m"], info["ends"]["end1"]["point_m"]], float)
    return float(np.mean(strand_coordinate(ends, info)))
