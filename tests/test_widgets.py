"""Each interactive panel's callbacks, driven from Python under the static backend: setting a control's
value runs what a drag in JupyterLab runs, and the view's meshes must change."""

import os

import numpy as np
import pytest

pytest.importorskip("ipywidgets")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

from zpt_lib import widgets as W  # noqa: E402
from zpt_lib.config import REPO_ROOT  # noqa: E402


@pytest.fixture(scope="module")
def prior():
    from zpt_lib.prior import load_prior

    return load_prior(REPO_ROOT / "checkpoints" / "pose_prior_human.pt")[0]


def _find(panel, kind, description=None):
    found = []

    def walk(w):
        if isinstance(w, kind) and (description is None or w.description == description):
            found.append(w)
        for child in getattr(w, "children", ()):
            walk(child)

    walk(panel)
    assert found, f"no {kind.__name__} {description or ''} in the panel"
    return found if description is None else found[0]


def test_the_latent_explorer_has_a_slider_per_dimension_and_re_poses(prior, bodies):
    import ipywidgets as widgets

    panel, plotter = W.latent_explorer(prior, bodies[0])
    sliders = _find(panel, widgets.FloatSlider)
    assert len(sliders) == prior.config.latent_dim == 32
    mesh = plotter.meshes[0]
    rest = np.array(mesh.points)
    sliders[3].value = 2.0
    moved = np.array(mesh.points)
    assert not np.allclose(moved, rest)
    _find(panel, widgets.Button, "sample a pose").click()
    assert any(s.value != 0 for s in sliders) and not np.allclose(np.array(mesh.points), moved)
    plotter.close()


def test_the_clip_player_shows_the_frame_it_is_set_to(bodies, prior):
    import ipywidgets as widgets

    from data_gen.poses import euler_to_rotmat, make_clip
    from zpt_lib.skeleton import pose_character

    body = bodies[0]
    frames = pose_character(body, euler_to_rotmat(make_clip("walk", 0, n_frames=6).euler).float().numpy())
    panel, plotter = W.clip_player({"a": frames, "b": frames[::-1]}, body.faces)
    slider = _find(panel, widgets.IntSlider, "frame")
    assert slider.max == 5 and _find(panel, widgets.Play, "play").max == 5
    first = [np.array(m.points) for m in plotter.meshes[:2]]
    slider.value = 5
    assert not np.allclose(np.array(plotter.meshes[0].points), first[0])
    assert np.allclose(np.array(plotter.meshes[1].points) - [1.1, 0, 0], W.viz.turned(frames[0], -50), atol=1e-5)
    plotter.close()


def test_the_ttt_panel_retunes_when_a_weight_or_the_step_count_moves(tiny_ttt, bodies):
    import ipywidgets as widgets

    from zpt_lib import ttt as T

    field, body, character, codes = tiny_ttt
    code, c = codes[:1], bodies[3]
    panel, plotter = W.ttt_panel(field, character, body, code, c.vertices, c.faces, T.TTTConfig(steps=3))
    readout, = _find(panel, widgets.HTML)
    first, text = np.array(plotter.meshes[0].points), readout.value
    assert "PMD" in text and "3 steps" in text
    _find(panel, widgets.IntSlider, "steps").value = 0  # M as trained
    assert "0 steps" in readout.value
    assert np.allclose(np.array(plotter.meshes[0].points), T.deform_with(field, character, code)[0])
    assert not np.allclose(np.array(plotter.meshes[0].points), first)
    plotter.close()


def test_the_character_picker_swaps_the_character_shown(bodies):
    panel, plotter = W.character_picker({f"b{i}": (b.vertices, b.faces, b.parts) for i, b in enumerate(bodies[:2])})
    assert np.allclose(np.array(plotter.meshes[0].points), bodies[0].vertices)
    panel.value = "b1"
    assert len(plotter.meshes) == 1 and np.allclose(np.array(plotter.meshes[0].points), bodies[1].vertices)
    plotter.close()


def test_the_character_picker_shows_several_meshes_side_by_side(bodies):
    a, b = bodies[0], bodies[1]
    panel, plotter = W.character_picker({"a": [(a.vertices, a.faces, a.parts), (a.vertices + 0.1, a.faces, None)],
                                         "b": [(b.vertices, b.faces, b.parts), (b.vertices + 0.2, b.faces, None)]},
                                        titles=["first", "second"])
    panel.value = "b"
    meshes = [np.array(m.points) for m in plotter.meshes]
    assert len(meshes) == 2  # replaced, not added
    shift = meshes[1] - (b.vertices + 0.2)  # the second mesh is moved right, as a whole, clear of the first
    assert np.allclose(meshes[0], b.vertices) and np.allclose(shift, shift[0], atol=1e-5)
    assert shift[0][0] >= max(1.1, np.ptp(a.vertices[:, 0])) and np.allclose(shift[0][1:], 0, atol=1e-6)
    plotter.close()
