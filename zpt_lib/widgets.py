"""Interactive panels of the course: ipywidgets controls beside a pyvista 3D view.

Each function returns ``(panel, plotter)``: display the panel, then ``plotter.show()``. In JupyterLab
with the trame backend (``make lab``) the view follows the controls; under the static backend (nbval,
the tests) the callbacks still run and change the meshes, and the stored picture is the first state.
The callbacks are the controls' ``observe`` handlers, so setting a control's value from Python runs
exactly what a drag in the browser runs (``tests/test_widgets.py`` does that for each panel).

The controls update on release (``continuous_update=False``): each update re-poses a mesh or runs a
short test-time training, which takes from a few milliseconds to about a second on 2 cores.
"""

from __future__ import annotations

import numpy as np

from zpt_lib import viz


#: The size in pixels of one character's tile in a panel's view.
TILE = (380, 440)


def _plotter(columns: int = 1):
    import pyvista as pv

    plotter = pv.Plotter(window_size=(TILE[0] * columns, TILE[1]))
    plotter.set_background("white")
    return plotter


def _slider(description: str, value: float, low: float, high: float, step: float, integer: bool = False,
            digits: int = 2):
    import ipywidgets as widgets

    shown = {} if integer else {"readout_format": f".{digits}f"}  # the edge weight (0.003) needs 3 digits
    kind = widgets.IntSlider if integer else widgets.FloatSlider
    return kind(value=value, min=low, max=high, step=step, description=description, continuous_update=False,
                layout=widgets.Layout(width="260px"), style={"description_width": "70px"}, **shown)


def latent_explorer(prior, character, seed: int = 0):
    """One slider per dimension of the pose code (all of them) and a "sample" button that draws a
    code from the prior; ``character`` (a rigged body) re-poses by LBS with the decoded rotations."""
    import ipywidgets as widgets

    from zpt_lib.prior import decode, sample
    from zpt_lib.skeleton import pose_character

    code = np.zeros((1, prior.config.latent_dim), np.float32)
    plotter = _plotter()
    mesh = viz.add_character(plotter, character.vertices, character.faces, parts=character.parts)
    viz.frame_front(plotter, 1, 1, 1.1, TILE)
    sliders = [_slider(f"z{i}", 0.0, -2.5, 2.5, 0.1) for i in range(len(code[0]))]
    button = widgets.Button(description="sample a pose", icon="random")
    state = {"busy": False, "draws": seed}

    def show():
        mesh.points = pose_character(character, decode(prior, code)[0])
        plotter.render()

    def on_slide(change):
        code[0, sliders.index(change["owner"])] = change["new"]
        if not state["busy"]:
            show()

    def on_sample(_=None):
        drawn = sample(prior, 1, seed=state["draws"])[0]
        state["draws"] += 1
        state["busy"] = True  # one re-pose for the whole code, not one per slider
        for slider, value in zip(sliders, drawn):
            slider.value = float(np.clip(np.round(value, 1), slider.min, slider.max))
        state["busy"] = False
        show()

    for slider in sliders:
        slider.observe(on_slide, names="value")
    button.on_click(on_sample)
    grid = widgets.GridBox(sliders, layout=widgets.Layout(grid_template_columns="repeat(4, 270px)"))
    return widgets.VBox([button, grid]), plotter


def clip_player(clips: dict, faces, parts=None, turn: float = -50.0, fps: int = 10):
    """Play clips side by side: ``clips`` is {title: posed vertices (T, N, 3)}, all of one
    character (``faces``, optional ``parts`` for colour), turned by ``turn`` degrees about the
    vertical so that motion in depth (a stride, a kick) shows. A play button and a frame slider."""
    import ipywidgets as widgets

    titles = list(clips)
    frames = len(next(iter(clips.values())))
    plotter = _plotter(len(titles))
    meshes = [viz.add_character(plotter, viz.turned(clips[t][0], turn), faces, parts=parts, offset=(1.1 * i, 0, 0))
              for i, t in enumerate(titles)]
    viz.add_titles(plotter, titles, spacing=1.1)
    viz.frame_front(plotter, len(titles), 1, 1.1, TILE)
    play = widgets.Play(value=0, min=0, max=frames - 1, step=1, interval=int(1000 / fps), description="play")
    slider = widgets.IntSlider(value=0, min=0, max=frames - 1, description="frame", continuous_update=True)
    widgets.jslink((play, "value"), (slider, "value"))

    def on_frame(change):
        t = int(change["new"])
        for i, (mesh, title) in enumerate(zip(meshes, titles)):
            mesh.points = viz.turned(clips[title][t], turn) + np.array([1.1 * i, 0, 0], np.float32)
        plotter.render()

    slider.observe(on_frame, names="value")
    return widgets.HBox([play, slider]), plotter


def ttt_panel(field, character, body, code, truth, faces, base=None):
    """Test-time training, live: sliders for the steps and the three loss weights; each change
    tunes a fresh copy of M's heads on the pair (``character`` and ``body`` are TTT subjects,
    ``code`` one pose code (1, latent)), re-poses the character coloured by each vertex's distance
    to ``truth`` (N, 3; cm on a height-1 character) and prints PMD and ELS beside the settings."""
    from dataclasses import replace

    import ipywidgets as widgets

    from zpt_lib import ttt as T
    from zpt_lib.metrics import els, pmd, vertex_distances

    base = base or T.TTTConfig()
    controls = {"steps": _slider("steps", base.steps, 0, 30, 1, integer=True),
                "w_volume": _slider("volume", base.w_volume, 0.0, 0.2, 0.01),
                "w_edge": _slider("edge", base.w_edge, 0.0, 0.05, 0.001, digits=3),
                "w_driving": _slider("driving", base.w_driving, 0.0, 6.0, 0.25)}
    readout = widgets.HTML()
    plotter = _plotter()
    posed = T.deform_with(field, character, code)[0]
    mesh = viz.add_character(plotter, posed, faces, scalars=vertex_distances(posed, truth), cmap="magma_r", clim=(0, 10),
                             scalar_bar_args={"title": "distance to GT (cm)", "vertical": True,
                                                                     "position_x": 0.84, "position_y": 0.1})
    viz.frame_front(plotter, 1, 1, 1.1, TILE)

    def update(_=None):
        cfg = replace(base, **{name: control.value for name, control in controls.items()})
        params = T.fine_tune(field, character, body, code, cfg)[0] if cfg.steps > 0 else None
        posed = T.deform_with(field, character, code, params)[0]
        mesh.points = posed
        mesh.point_data["value"] = vertex_distances(posed, truth)
        plotter.render()
        readout.value = (f"<b>PMD {pmd(posed[None], truth[None]):.2f}</b> &nbsp; ELS {els(posed[None], truth[None], faces):.3f}"
                         f" &nbsp; ({cfg.steps} steps)")

    for control in controls.values():
        control.observe(update, names="value")
    update()
    return widgets.VBox([widgets.HBox(list(controls.values())[:2]), widgets.HBox(list(controls.values())[2:]),
                         readout]), plotter


def character_picker(characters: dict, titles=None):
    """Pick a character to look at: ``characters`` is {name: (vertices, faces, parts)}, or {name: a list
    of them} shown side by side (the same character posed by several methods, say, under ``titles``);
    the view shows the chosen one, coloured by its parts."""
    import ipywidgets as widgets

    shown = {name: meshes if isinstance(meshes, list) else [meshes] for name, meshes in characters.items()}
    names, columns = list(shown), max(len(meshes) for meshes in shown.values())
    # side by side without overlap: as far apart as the widest mesh of any character is wide
    spacing = max(1.1, 1.05 * max(float(np.ptp(np.asarray(m[0])[:, 0])) for ms in shown.values() for m in ms))
    plotter = _plotter(columns)

    def show(name):
        for k, (vertices, faces, parts) in enumerate(shown[name]):  # each replaces the one shown in its place
            viz.add_character(plotter, vertices, faces, parts=parts, offset=(spacing * k, 0, 0), name=f"picked {k}")
        plotter.render()

    picker = widgets.Dropdown(options=names, value=names[0], description="character")
    picker.observe(lambda change: show(change["new"]), names="value")
    show(names[0])
    if titles:
        viz.add_titles(plotter, titles, spacing, columns)
    viz.frame_front(plotter, columns, 1, spacing, TILE)
    return picker, plotter
