"""Offscreen rendering (no display): PNGs of the fixed size, not blank, deterministic cameras."""

from __future__ import annotations

import os

import numpy as np
import pipeline_fakes as fakes
import pytest

from ropefem.render import WINDOW_SIZE, local_axis, render_solution, setup_offscreen

CASE = {
    "strand": {"core_diameter_m": 0.002, "layers": [{"n_wires": 6, "wire_diameter_m": 0.0019}]},
    "placement": {"kind": "straight", "length_m": 0.01},
    "material": {"yield_strength_Pa": 1.5e9},
}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("render")
    mesh = fakes.FakeMesh(CASE, None)
    fakes.FakeSolution(CASE, mesh, 1000.0).write(out / "sol")
    return mesh, render_solution(out / "sol" / "solution.vtu", out / "fig", info=mesh.info)


def test_backend_is_offscreen():
    """EGL where libEGL is installed (make's sysdeps install it), else OSMesa; never the default
    (X11) window, which needs a display."""
    import ctypes.util

    if not (ctypes.util.find_library("EGL") or ctypes.util.find_library("OSMesa")) and (
        "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ
    ):
        pytest.skip("neither libEGL nor libOSMesa on this machine")
    assert setup_offscreen() in ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
    import pyvista as pv

    assert pv.OFF_SCREEN is True


def test_pngs_right_size_and_not_blank(rendered):
    from PIL import Image

    _, paths = rendered
    assert [p.name for p in paths] == ["von_mises.png", "section.png", "layers.png", "contact_pressure.png"]
    for p in paths:
        img = np.asarray(Image.open(p).convert("RGB"))
        assert img.shape == (WINDOW_SIZE[1], WINDOW_SIZE[0], 3), p.name
        colours = np.unique(img.reshape(-1, 3), axis=0)
        assert len(colours) > 50, f"{p.name}: only {len(colours)} colours"
        background = np.all(img == 255, axis=2).mean()  # white background
        assert 0.05 < 1 - background, f"{p.name}: {100 * (1 - background):.1f} % drawn"


def test_local_axis_of_a_straight_strand(rendered):
    """The fake strand's wires run along z: the section normal must be the z axis."""

    mesh, _ = rendered
    axis = local_axis(mesh.grid, np.array([0.0, 0.0, 0.005]), mesh.info)
    assert abs(abs(axis[2]) - 1.0) < 1e-6
