"""Pictures: part colours, pyvista scenes, off-screen gallery images.

pyvista is imported inside each function. Set ``PYVISTA_OFF_SCREEN=true`` (and
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` on a machine without a display) in the
environment before Python starts; the Makefile and CI do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from zpt_lib.parts import K


def part_colors(n: int = K) -> np.ndarray:
    """``n`` distinct RGB colours (uint8), stable across runs, for part labels."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return (np.array([cmap(i % 20)[:3] for i in range(n)]) * 255).astype(np.uint8)


def to_polydata(vertices, faces):
    import pyvista as pv

    faces = np.asarray(faces, dtype=np.int64)
    cells = np.hstack([np.full((len(faces), 1), 3), faces]).ravel()
    return pv.PolyData(np.asarray(vertices, dtype=np.float32), cells)


def add_character(plotter, vertices, faces, parts=None, offset=(0.0, 0.0, 0.0), color="#d9c3a5",
                  scalars=None, **kwargs):
    """Add a mesh to ``plotter``, coloured by part label when ``parts`` is given."""
    mesh = to_polydata(np.asarray(vertices) + np.asarray(offset, np.float32), faces)
    if parts is not None:
        mesh.point_data["rgb"] = part_colors()[np.asarray(parts) % K]
        plotter.add_mesh(mesh, scalars="rgb", rgb=True, smooth_shading=True, **kwargs)
    elif scalars is not None:
        mesh.point_data["value"] = np.asarray(scalars)
        plotter.add_mesh(mesh, scalars="value", smooth_shading=True, **kwargs)
    else:
        plotter.add_mesh(mesh, color=color, smooth_shading=True, **kwargs)
    return mesh


def turned(vertices, degrees: float) -> np.ndarray:
    """The vertices turned about the vertical (+y) axis through their bounding box's centre: seen
    from the front afterwards, a character turned by -50 degrees shows its side and front at once
    (a stride or a kick, which moves in depth, becomes visible)."""
    from zpt_lib.geometry import turn_about_y

    v = np.asarray(vertices, np.float64)
    centre = (v.min(0) + v.max(0)) / 2
    return ((v - centre) @ turn_about_y(np.radians(degrees)).T + centre).astype(np.float32)


#: A colour bar under the characters (with ``frame_front(..., legend_room=0.25)``), never over a body.
LEGEND_UNDER = {"position_x": 0.3, "position_y": 0.03, "width": 0.4, "height": 0.08, "color": "black"}


def gallery(items, path=None, spacing: float = 1.1, titles=None, columns: int | None = None,
            tile=(300, 420)):
    """Lay meshes out in a grid, front view, and save a PNG to ``path`` if given.

    items: list of ``(vertices, faces, parts_or_None)``. Returns the plotter (for notebooks).
    """
    import pyvista as pv

    columns = columns or len(items)
    rows = -(-len(items) // columns)
    plotter = pv.Plotter(off_screen=path is not None,
                         window_size=[tile[0] * columns, tile[1] * rows])
    plotter.set_background("white")
    for i, (vertices, faces, parts) in enumerate(items):
        row, col = divmod(i, columns)
        offset = (col * spacing, -row * 1.25, 0.0)
        add_character(plotter, vertices, faces, parts, offset=offset)
    if titles:
        add_titles(plotter, titles, spacing, columns)
    frame_front(plotter, columns, rows, spacing, tile)
    if path is not None:
        from zpt_lib.io import atomic_path

        with atomic_path(path) as tmp:
            plotter.screenshot(str(tmp))
    return plotter


def add_titles(plotter, titles, spacing: float = 1.1, columns: int | None = None) -> None:
    """A title over each character of a grid laid out as :func:`gallery` lays it out (height 1,
    ``spacing`` apart, ``columns`` per row), so that no caption covers a body."""
    columns = columns or len(titles)
    for i, title in enumerate(titles):
        row, col = divmod(i, columns)
        plotter.add_point_labels([np.array((col * spacing, -row * 1.25 + 1.08, 0.0))], [title], font_size=14,
                                 shape=None, show_points=False, text_color="black", justification_horizontal="center")


def frame_front(plotter, columns, rows, spacing, tile, legend_room: float = 0.0):
    """Orthographic front view that fills the window with the grid of characters; ``legend_room``:
    extra height (in character heights) left free under the grid for a colour bar."""
    half = max(0.6, spacing / 2)  # characters wider than 1.2 are laid out further apart
    x0, x1 = -half, (columns - 1) * spacing + half
    y0, y1 = -(rows - 1) * 1.25 - 0.05 - legend_room, 1.15
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, 0.0)
    plotter.enable_parallel_projection()
    plotter.camera.focal_point = centre
    plotter.camera.position = (centre[0], centre[1], 10.0)
    plotter.camera.up = (0.0, 1.0, 0.0)
    aspect = (tile[0] * columns) / (tile[1] * rows)
    plotter.camera.parallel_scale = 0.52 * max(y1 - y0, (x1 - x0) / aspect)


def export_scene(plotter, path, captions) -> Path:
    """Write ``plotter``'s scene as one standalone HTML page (pyvista's trame export: rotate and zoom
    it in any browser, offline), with ``captions`` (one per character, left to right) over the view.
    The export keeps meshes, not text actors, so the captions are put into the page as HTML: added
    to the document itself once the page has loaded, since the viewer replaces the page's body."""
    import html
    import json

    from zpt_lib.io import atomic_path

    cells = "".join(f'<span style="flex:1;text-align:center">{html.escape(c)}</span>' for c in captions)
    script = ("<script>window.addEventListener('load', function () {\n"
              "  var bar = document.createElement('div');\n  bar.id = 'zpt-captions';\n"
              "  bar.style.cssText = 'position:fixed;top:0;left:0;right:0;z-index:10;display:flex;padding:8px 0;"
              "font:15px sans-serif;background:rgba(255,255,255,0.8)';\n"
              f"  bar.innerHTML = {json.dumps(cells)};\n  document.documentElement.appendChild(bar);\n}});</script>\n")
    with atomic_path(path) as tmp:
        plotter.trame.export_html(str(tmp))
        page = Path(tmp).read_text(encoding="utf-8")
        if page.count("</head>") != 1:
            raise ValueError(f"{path}: pyvista's HTML export has changed (no single </head>); cannot add captions")
        Path(tmp).write_text(page.replace("</head>", script + "</head>", 1), encoding="utf-8")
    return Path(path)
