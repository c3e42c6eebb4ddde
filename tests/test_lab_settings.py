"""JupyterLab as `make lab` starts it: widget callbacks on the kernel's main thread.

JupyterLab 4.6 sends widget messages to a kernel *subshell* by default, so a slider's callback runs on
another thread than the one that owns the 3D view's OpenGL context: each move then printed VTK errors
and turned the view to noise (seen in notebook 04). The install step copies
``tools/jupyterlab/overrides.json`` into the venv, where Lab reads its defaults."""

import json
import sys
from pathlib import Path

from zpt_lib.config import REPO_ROOT

PLUGIN, KEY = "@jupyterlab/apputils-extension:kernels-settings", "commsOverSubshells"


def test_the_overrides_keep_widget_messages_off_subshells():
    overrides = json.loads((REPO_ROOT / "tools" / "jupyterlab" / "overrides.json").read_text())
    assert overrides[PLUGIN][KEY] == "disabled"


def test_the_installed_lab_knows_that_setting_and_reads_our_overrides():
    schema = Path(sys.prefix) / "share" / "jupyter" / "lab" / "schemas" / "@jupyterlab" / "apputils-extension" / \
        "kernels-settings.json"
    assert schema.is_file(), "JupyterLab moved its kernel settings: update tools/jupyterlab/overrides.json"
    properties = json.loads(schema.read_text())["properties"]
    assert "disabled" in [option["const"] for option in properties[KEY]["oneOf"]]
    installed = Path(sys.prefix) / "share" / "jupyter" / "lab" / "settings" / "overrides.json"
    assert json.loads(installed.read_text()) == json.loads((REPO_ROOT / "tools" / "jupyterlab" / "overrides.json")
                                                           .read_text()), "run make (the install step copies it)"
