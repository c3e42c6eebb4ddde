"""pyvista's live views (``make lab``) start without reaching for the internet."""

import subprocess
import sys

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
