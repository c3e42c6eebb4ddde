"""pyvista's live views (``make lab``): offline, a picture kept beside each, toolbars folded (``make test-browser``
checks them in a real browser)."""

import subprocess
import sys

import numpy as np

from zpt_lib.config import REPO_ROOT

LAUNCH = """
import aiohttp

def no_network(*args, **kwargs):
    raise SystemExit("a 3D view reached for the network")

aiohttp.ClientSession.get = no_network  # what trame-vtklocal downloads its WebAssembly bundle with
from zpt_lib.notebook import setup
setup()
import pyvista as pv
from trame_pyvista.jupyter import launch_server
launch_server("zpt-offline-test", port=0)
print("launched")
"""


def test_a_live_view_server_starts_offline():
    done = subprocess.run([sys.executable, "-c", LAUNCH], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "launched" in done.stdout, done.stdout + done.stderr
    assert "Traceback" not in done.stderr and "gitlab" not in done.stderr, done.stderr


def test_a_live_view_also_carries_its_picture(monkeypatch):
    import base64
    import io
    from types import SimpleNamespace

    import pyvista as pv
    from PIL import Image
    from trame_pyvista import jupyter

    from zpt_lib.notebook import keep_pictures_of_live_views

    class LiveView:  # what trame-pyvista's widget returns: (data, metadata)
        def _repr_mimebundle_(self, **kwargs):
            return {"text/plain": "<live view>", "application/vnd.jupyter.widget-view+json": {"model_id": "m"}}, {}

    monkeypatch.setattr(jupyter, "Widget", LiveView)
    keep_pictures_of_live_views()
    plotter = pv.Plotter(off_screen=True, window_size=(120, 90))
    plotter.add_mesh(pv.Sphere())
    view = LiveView()
    view.viewer = SimpleNamespace(plotter=plotter)
    data, _ = view._repr_mimebundle_()
    assert data["text/plain"] == "<live view>" and "application/vnd.jupyter.widget-view+json" in data
    picture = np.asarray(Image.open(io.BytesIO(base64.b64decode(data["image/png"]))))
    assert picture.shape[:2] == (90, 120) and picture.std() > 0  # the view's picture, not a blank
    plotter.close()


def test_view_toolbars_start_folded():
    from trame_pyvista.jupyter import show_trame

    from zpt_lib.notebook import setup

    setup()
    assert show_trame.__kwdefaults__["collapse_menu"] is True
