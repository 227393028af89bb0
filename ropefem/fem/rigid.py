"""Rigid analytic obstacles for the contact stage (an option for the sheave): a cylinder
(contact from outside), a torus groove (contact from inside) or a half-space. Each gives the
exact gap and outward obstacle normal at points, ``gap_normal(x) -> (g, n)``;
:func:`ropefem.fem.contact.build_rigid` turns them into contact rows (and re-exports them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RigidCylinder", "RigidPlane", "RigidGroove"]


@dataclass(frozen=True)
class RigidCylinder:
    """Rigid circular cylinder (contact from outside): axis through ``center`` along ``axis``."""

    center: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius_m: float

    def gap_normal(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = np.asarray(self.axis, float) / np.linalg.norm(self.axis)
        r = x - np.asarray(self.center, float)
        r -= (r @ a)[:, None] * a
        d = np.linalg.norm(r, axis=1)
        return d - self.radius_m, r / d[:, None]


@dataclass(frozen=True)
class RigidPlane:
    """Rigid half-space below the plane through ``point`` with outward unit normal ``normal``
    (the body lies on the side the normal points to)."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]

    def gap_normal(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = np.asarray(self.normal, float) / np.linalg.norm(self.normal)
        return (x - np.asarray(self.point, float)) @ n, np.broadcast_to(n, x.shape).copy()


@dataclass(frozen=True)
class RigidGroove:
    """Rigid torus groove (contact from inside): groove circle of radius ``pitch_radius_m`` about
    ``axis`` through ``center`` (the sheave), groove radius ``groove_radius_m``; the outward
    normal of the obstacle points toward the groove centre circle."""

    center: tuple[float, float, float]
    axis: tuple[float, float, float]
    pitch_radius_m: float
    groove_radius_m: float

    def gap_normal(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = np.asarray(self.axis, float) / np.linalg.norm(self.axis)
        r = x - np.asarray(self.center, float)
        z = r @ a
        rp = r - z[:, None] * a
        rho = np.linalg.norm(rp, axis=1)
        c = rp / rho[:, None] * self.pitch_radius_m  # nearest point of the groove circle
        v = x - np.asarray(self.center, float) - c
        d = np.linalg.norm(v, axis=1)
        return self.groove_radius_m - d, -v / d[:, None]
