"""Offscreen PNG renders of a solution (pyvista / VTK, no display needed).

VTK >= 9.4 picks its OpenGL window at run time: on a headless Linux machine it renders
through EGL (Mesa llvmpipe: Debian ``libegl1``, ``libegl-mesa0``, ``libgl1-mesa-dri``) or
OSMesa (``libosmesa6``).  :func:`setup_offscreen` chooses EGL when its library is present
(else OSMesa) *before* the first render window exists, so VTK never tries an X server.

Images are reproducible: fixed window size, fixed theme, cameras computed only from the
geometry, no anti-aliasing.  Views (see :func:`render_solution`):

* ``von_mises.png`` — the deformed strand (displacement magnified, factor in the title)
  coloured by von Mises stress;
* ``section.png`` — a cut normal to the local strand axis through the von Mises hot spot;
* ``layers.png`` — each wire layer alone, same colour scale;
* ``contact_pressure.png`` — contact pressure on the sheave groove (or on the wire surfaces
  of a straight strand), when the solution carries a contact-pressure field.
"""

from __future__ import annotations

import ctypes.util
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .io import atomic_path

__all__ = [
    "WINDOW_SIZE",
    "setup_offscreen",
    "find_array",
    "render_solution",
    "render_von_mises",
    "render_section",
    "render_layers",
    "render_contact",
    "hot_spot",
    "local_axis",
]

#: every PNG has this size (px): width, height
WINDOW_SIZE = (1200, 800)
_BACKGROUND = "white"
_CMAP = "viridis"


def setup_offscreen() -> str:
    """Configure VTK/pyvista for offscreen rendering; returns the OpenGL window class chosen.

    Respects a ``VTK_DEFAULT_OPENGL_WINDOW`` the user already set.
    """
    if "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
        if ctypes.util.find_library("EGL"):
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
        elif ctypes.util.find_library("OSMesa"):
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkOSOpenGLRenderWindow"
    os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
    import pyvista as pv

    pv.OFF_SCREEN = True
    return os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "default")


def find_array(grid: Any, *words: str, prefer: str = "point") -> tuple[str, str] | None:
    """(association, name) of the first array whose lower-case name contains all ``words``.

    Point data are searched first (``prefer="point"``), then cell data.
    """
    order = ("point", "cell") if prefer == "point" else ("cell", "point")
    for assoc in order:
        data = grid.point_data if assoc == "point" else grid.cell_data
        for name in sorted(data.keys()):
            low = name.lower()
            if all(w in low for w in words):
                return assoc, name
    return None


def _von_mises(grid: Any) -> tuple[str, str]:
    found = find_array(grid, "mises")
    if found is None:
        raise ValueError("solution has no von Mises array (looked for a name containing 'mises')")
    return found


def _displacement(grid: Any) -> str | None:
    for words in (("displacement",), ("disp",)):
        hit = find_array(grid, *words)
        if hit and hit[0] == "point" and np.asarray(grid.point_data[hit[1]]).ndim == 2:
            return hit[1]
    if "u" in grid.point_data and np.asarray(grid.point_data["u"]).ndim == 2:
        return "u"
    return None


def _cell_ids(grid: Any, word: str) -> np.ndarray | None:
    hit = find_array(grid, word, "id", prefer="cell")
    if hit is None or hit[0] != "cell":
        return None
    return np.asarray(grid.cell_data[hit[1]]).astype(int)


def hot_spot(grid: Any) -> tuple[np.ndarray, float]:
    """Location (m) and value (Pa) of the largest von Mises stress."""
    assoc, name = _von_mises(grid)
    vals = np.asarray(grid.point_data[name] if assoc == "point" else grid.cell_data[name], dtype=float)
    i = int(np.nanargmax(vals))
    where = grid.points[i] if assoc == "point" else grid.cell_centers().points[i]
    return np.asarray(where, dtype=float), float(vals[i])


def local_axis(grid: Any, point: np.ndarray, info: dict | None = None) -> np.ndarray:
    """Unit strand-axis direction near ``point``: principal direction of the core wire's
    nodes closest to it (the core is straight along the strand centreline, bent or not);
    falls back to the longest bounding-box extent."""
    wire = _cell_ids(grid, "wire")
    if wire is not None and np.any(wire == 0):
        core = grid.extract_cells(np.flatnonzero(wire == 0))
        pts = np.asarray(core.points)
        k = min(len(pts), 400)
        if k >= 10:
            _, idx = cKDTree(pts).query(point, k=k)
            sel = pts[np.atleast_1d(idx)]
            sel = sel - sel.mean(axis=0)
            _, _, vt = np.linalg.svd(sel, full_matrices=False)
            axis = vt[0]
            return axis / np.linalg.norm(axis) * (1.0 if axis[np.argmax(np.abs(axis))] > 0 else -1.0)
    ends = (info or {}).get("ends", {})
    if "end1" in ends:
        a = np.asarray(ends["end1"]["axis"], dtype=float)
        return a / np.linalg.norm(a)
    b = np.asarray(grid.bounds).reshape(3, 2)
    axis = np.zeros(3)
    axis[int(np.argmax(b[:, 1] - b[:, 0]))] = 1.0
    return axis


def _frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors normal to ``axis``, chosen deterministically."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    n1 = np.cross(axis, helper)
    n1 /= np.linalg.norm(n1)
    return n1, np.cross(axis, n1)


def _surface(grid: Any) -> Any:
    try:
        return grid.extract_surface(algorithm="dataset_surface")
    except TypeError:  # pyvista without the keyword
        return grid.extract_surface()


def _plotter(shape: tuple[int, int] = (1, 1)) -> Any:
    setup_offscreen()
    import pyvista as pv

    p = pv.Plotter(
        off_screen=True, window_size=list(WINDOW_SIZE), shape=shape, border=False, theme=pv.themes.DocumentTheme()
    )
    p.set_background(_BACKGROUND)
    return p


def _save(p: Any, path: Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        p.screenshot(str(tmp), window_size=list(WINDOW_SIZE))
    p.close()
    return path


def _look(p: Any, center: np.ndarray, view_dir: np.ndarray, up: np.ndarray, parallel: bool = False) -> None:
    p.camera_position = [tuple(center + view_dir), tuple(center), tuple(up)]
    if parallel:
        p.enable_parallel_projection()
    p.reset_camera()


def _scalar_bar(title: str) -> dict[str, Any]:
    return {
        "title": title,
        "vertical": True,
        "position_x": 0.88,
        "position_y": 0.15,
        "height": 0.7,
        "width": 0.06,
        "fmt": "%.4g",
        "color": "black",
    }


def _vm_mpa(grid: Any) -> tuple[Any, str]:
    """Copy of ``grid`` with a 'von Mises (MPa)' array (readable colour-bar numbers)."""
    assoc, name = _von_mises(grid)
    g = grid.copy()
    data = g.point_data if assoc == "point" else g.cell_data
    data["vm_MPa"] = np.asarray(data[name], dtype=float) / 1e6
    return g, assoc


def _overview_camera(grid: Any, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n1, n2 = _frame(axis)
    center = np.asarray(grid.center)
    view = n1 + 0.45 * n2 + 0.25 * axis
    return center, view / np.linalg.norm(view), n2


def _split(grid: Any, info: dict | None) -> tuple[Any, Any]:
    """(wires only, sheave or None)."""
    sheave = _sheave_cells(grid, info)
    if sheave is None:
        return grid, None
    wires = np.setdiff1d(np.arange(grid.n_cells), sheave)
    return grid.extract_cells(wires), grid.extract_cells(sheave)


def render_von_mises(grid: Any, path: Path, info: dict | None = None, magnify: float | None = None) -> Path:
    """Deformed strand coloured by von Mises (MPa), the sheave (if any) in translucent grey;
    displacement magnified so the largest is 5 % of the strand's size unless ``magnify`` is given."""
    grid, sheave = _split(grid, info)
    g, assoc = _vm_mpa(grid)
    title = "von Mises stress"
    disp = _displacement(g)
    if disp is not None:
        u = np.asarray(g.point_data[disp], dtype=float)
        umax = float(np.max(np.linalg.norm(u, axis=1))) if len(u) else 0.0
        if umax > 0:
            factor = magnify if magnify is not None else 0.05 * g.length / umax
            g = g.warp_by_vector(disp, factor=factor)
            if sheave is not None:
                sheave = sheave.warp_by_vector(disp, factor=factor)
            title += f", displacement x{factor:.3g}"
    axis = local_axis(grid, np.asarray(grid.center), info)
    center, view, up = _overview_camera(g, axis)
    surf = _surface(g)
    p = _plotter()
    p.add_mesh(
        surf,
        scalars="vm_MPa",
        preference=assoc,
        cmap=_CMAP,
        show_edges=False,
        scalar_bar_args=_scalar_bar("von Mises (MPa)"),
    )
    if sheave is not None:
        p.add_mesh(_surface(sheave), color="lightgrey", opacity=0.3)
    p.add_text(title, position="upper_left", font_size=12, color="black")
    _look(p, center, view, up)
    p.reset_camera(bounds=surf.bounds)
    return _save(p, path)


def render_section(
    grid: Any,
    path: Path,
    info: dict | None = None,
    hot_spot_m: Sequence[float] | None = None,
    hot_value_Pa: float | None = None,
) -> Path:
    """Cut normal to the local strand axis through the wires' von Mises hot spot (the sheave,
    if any, is cut too), coloured by von Mises.  ``hot_spot_m``: the FE stage's reported hot
    spot (it excludes the end zones); default the largest nodal value of ``grid``'s wires."""
    g, assoc = _vm_mpa(grid)
    if hot_spot_m is not None:
        where = np.asarray(hot_spot_m, dtype=float)
        value = float(hot_value_Pa) if hot_value_Pa is not None else float("nan")
    else:
        where, value = hot_spot(_split(grid, info)[0])
    axis = local_axis(grid, where, info)
    cut = g.slice(normal=tuple(axis), origin=tuple(where))
    n1, n2 = _frame(axis)
    p = _plotter()
    if cut.n_points:
        p.add_mesh(cut, scalars="vm_MPa", preference=assoc, cmap=_CMAP, scalar_bar_args=_scalar_bar("von Mises (MPa)"))
        edges = cut.extract_feature_edges(boundary_edges=True, feature_edges=False, manifold_edges=False)
        if edges.n_points:
            p.add_mesh(edges, color="black", line_width=1)
    import pyvista as pv

    p.add_mesh(pv.PolyData(where[None, :]), color="red", point_size=14, render_points_as_spheres=True)
    p.add_text(
        f"section at the hot spot: {value / 1e6:.0f} MPa at "
        f"({where[0] * 1e3:.2f}, {where[1] * 1e3:.2f}, {where[2] * 1e3:.2f}) mm",
        position="upper_left",
        font_size=11,
        color="black",
    )
    center = np.asarray(cut.center) if cut.n_points else where
    _look(p, center, axis, n2, parallel=True)
    return _save(p, path)


def render_layers(grid: Any, path: Path, info: dict | None = None) -> Path | None:
    """One panel per wire layer (core = layer 0), same von Mises colour scale."""
    grid = _split(grid, info)[0]
    layer = _cell_ids(grid, "layer")
    if layer is None:
        return None
    g, assoc = _vm_mpa(grid)
    data = g.point_data if assoc == "point" else g.cell_data
    vm = np.asarray(data["vm_MPa"])
    layers = sorted(int(x) for x in np.unique(layer) if x >= 0)
    if not layers:
        return None
    clim = (float(np.nanmin(vm)), float(np.nanmax(vm)))
    cols = min(2, len(layers))
    rows = math.ceil(len(layers) / cols)
    axis = local_axis(grid, np.asarray(grid.center), info)
    p = _plotter((rows, cols))
    for k, lay in enumerate(layers):
        p.subplot(k // cols, k % cols)
        part = _surface(g.extract_cells(np.flatnonzero(layer == lay)))
        p.add_mesh(
            part,
            scalars="vm_MPa",
            preference=assoc,
            cmap=_CMAP,
            clim=clim,
            show_scalar_bar=(k == len(layers) - 1),
            scalar_bar_args=_scalar_bar("von Mises (MPa)"),
        )
        p.add_text(f"layer {lay}" + (" (core)" if lay == 0 else ""), position="upper_left", font_size=10, color="black")
        center, view, up = _overview_camera(g, axis)
        _look(p, center, view, up)
    return _save(p, path)


def _sheave_cells(grid: Any, info: dict | None) -> np.ndarray | None:
    """Cell indices of the sheave body, if there is one."""
    body = _cell_ids(grid, "body")
    wire = _cell_ids(grid, "wire")
    n_wires = int((info or {}).get("n_wires", 0) or 0)
    if (info or {}).get("placement", {}).get("kind") != "sheave":
        return None
    for ids in (body, wire):
        if ids is None:
            continue
        mask = (ids < 0) | (ids >= n_wires) if n_wires else ids < 0
        if np.any(mask):
            return np.flatnonzero(mask)
    return None


def render_contact(
    grid: Any, path: Path, info: dict | None = None, contact: Any = None, sheave_pairs: Sequence[int] | None = None
) -> Path | None:
    """Contact pressure (MPa) on the sheave groove, or on the wire surfaces without a sheave.

    ``contact`` is the FE stage's ``contact.vtu`` (slave facets with cell data
    ``contact_pressure`` and ``pair``); the wires are the slaves of wire-sheave pairs, so the
    pressure they carry is the groove's, drawn over the (grey) groove surface.  Without
    ``contact``, a contact-pressure array on ``grid`` itself is used.
    """
    import pyvista as pv

    src = contact if contact is not None else grid
    hit = find_array(src, "contact", "pressure") or find_array(src, "pressure")
    if hit is None:
        return None
    assoc, name = hit
    g = src.copy()
    data = g.point_data if assoc == "point" else g.cell_data
    data["p_MPa"] = np.asarray(data[name], dtype=float) / 1e6
    sheave = _sheave_cells(grid, info)
    on_groove = False
    if contact is not None and sheave_pairs and "pair" in g.cell_data:
        keep = np.isin(np.asarray(g.cell_data["pair"]).astype(int), list(sheave_pairs))
        if np.any(keep):
            g, on_groove = g.extract_cells(np.flatnonzero(keep)), True
    if contact is None and sheave is not None:
        g, on_groove = g.extract_cells(sheave), True
    if contact is not None and assoc == "cell":  # candidate facets out of contact carry p = 0: drop them
        active = np.flatnonzero(np.asarray(g.cell_data["p_MPa"]) > 0)
        if len(active):
            g = g.extract_cells(active)
    surf = _surface(g) if not isinstance(g, pv.PolyData) else g
    where = "sheave groove" if on_groove else "wire surfaces"
    axis = local_axis(grid, np.asarray(grid.center), info)
    n1, n2 = _frame(axis)
    pl = (info or {}).get("placement", {})
    p = _plotter()
    if on_groove and "sheave_center_m" in pl:
        # look onto the groove from outside the sheave, radially, at the middle of the contact
        c = np.asarray(pl["sheave_center_m"], dtype=float)
        a = np.asarray(pl.get("sheave_axis", [0, 0, 1]), dtype=float)
        radial = np.asarray(surf.center) - c
        radial -= np.dot(radial, a) * a
        view = radial / (np.linalg.norm(radial) or 1.0)
        up, center = a, np.asarray(surf.center)
    else:
        center, view, up = _overview_camera(grid, axis)
    if on_groove and sheave is not None:
        p.add_mesh(_surface(grid.extract_cells(sheave)), color="lightgrey", opacity=0.35)
    elif contact is not None:  # wire-wire contact lines lie inside the strand: show it see-through
        p.add_mesh(_surface(_split(grid, info)[0]), color="lightgrey", opacity=0.2)
    p.add_mesh(
        surf, scalars="p_MPa", preference=assoc, cmap="plasma", scalar_bar_args=_scalar_bar("contact pressure (MPa)")
    )
    p.add_text(f"contact pressure on the {where}", position="upper_left", font_size=12, color="black")
    _look(p, center, view, up)
    if on_groove:  # frame the contact patch, not the whole sheave sector
        p.reset_camera(bounds=surf.bounds)
    return _save(p, path)


def render_solution(
    vtu: str | Path,
    out_dir: str | Path,
    info: dict | None = None,
    views: Sequence[str] = ("von_mises", "section", "layers", "contact_pressure"),
    hot_spot_m: Sequence[float] | None = None,
    hot_value_Pa: float | None = None,
) -> list[Path]:
    """Render the standard views of ``vtu`` into ``out_dir``; returns the PNGs written.

    ``hot_spot_m`` / ``hot_value_Pa``: where the section is cut (default: the largest nodal
    von Mises of the wires)."""
    setup_offscreen()
    import pyvista as pv

    vtu = Path(vtu)
    grid = pv.read(str(vtu))
    contact, sheave_pairs = None, None
    if (vtu.parent / "contact.vtu").is_file():
        contact = pv.read(str(vtu.parent / "contact.vtu"))
        if (vtu.parent / "results.json").is_file():
            pairs = json.loads((vtu.parent / "results.json").read_text()).get("contact_pairs", [])
            sheave_pairs = [k for k, pr in enumerate(pairs) if any("sheave" in str(n) for n in pr.get("names", []))]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in views:
        if name == "contact_pressure":
            path = render_contact(grid, out / f"{name}.png", info=info, contact=contact, sheave_pairs=sheave_pairs)
        elif name == "section":
            path = render_section(
                grid, out / f"{name}.png", info=info, hot_spot_m=hot_spot_m, hot_value_Pa=hot_value_Pa
            )
        else:
            path = {"von_mises": render_von_mises, "section": render_section, "layers": render_layers}[name](
                grid, out / f"{name}.png", info=info
            )
        if path is not None:
            written.append(Path(path))
    return written
