"""``make test-browser``: the course's live 3D in a real browser (Debian's chromium, headless).

1. Starts JupyterLab as ``make lab`` starts it (the trame backend, the venv's settings) on a copy of
   the notebooks, opens notebook 04, runs it down to the latent-space panel, moves the first slider
   and checks that the view changed and that no cell printed an error (the VTK "handleless buffer"
   errors of widget callbacks run off the kernel's main thread, a traceback from trame reaching
   for the internet, ...).
2. Saves the notebook, reloads the page and checks the 3D views still show a picture, not the text
   of a widget object.
3. Opens ``make demo``'s ``scene.html`` and checks its canvas is not blank and its captions are there.

Pictures and a summary (``result.json``) go to ``--out`` (default ``out/browser``). Needs the
``chromium`` package (``apt-get install chromium``) and playwright (``pip install playwright``; it
drives the system's chromium, nothing is downloaded). Exits 1 when a check fails.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
NOTEBOOK = "04_pose_field.ipynb"
PANEL_CELL = "latent_explorer(prior, body)"  # the cell of the panel that is checked
LAB_ENV = {"PYVISTA_OFF_SCREEN": "false", "PYVISTA_JUPYTER_BACKEND": "trame"}  # as `make lab` sets them


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_lab(root: Path, port: int, token: str, log):
    command = [str(Path(sys.executable).with_name("jupyter")), "lab", "--no-browser", "--allow-root",
               f"--port={port}", "--ip=127.0.0.1", f"--ServerApp.root_dir={root}",
               f"--IdentityProvider.token={token}", "--LabApp.expose_app_in_browser=True"]
    return subprocess.Popen(command, env={**os.environ, **LAB_ENV}, stdout=log, stderr=subprocess.STDOUT)


def wait_for(condition, timeout: float, what: str, every: float = 0.5):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(every)
    raise TimeoutError(f"gave up waiting for {what} after {timeout:.0f} s")


def picture(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)


# JavaScript run in the page: JupyterLab's application object (exposed by expose_app_in_browser)
NOTEBOOK_JS = """() => { const app = window.jupyterapp; const w = app && app.shell.currentWidget;
    return Boolean(w && w.content && w.content.widgets.length); }"""
PANEL_INDEX_JS = """(needle) => { const w = window.jupyterapp.shell.currentWidget;
    return w.content.widgets.findIndex(c => c.model.sharedModel.getSource().includes(needle)); }"""
EXECUTED_JS = """(i) => { const w = window.jupyterapp.shell.currentWidget;
    const kernel = w.sessionContext.session && w.sessionContext.session.kernel;
    return kernel && kernel.status === 'idle' && w.content.widgets[i].model.executionCount !== null; }"""
OUTPUTS_JS = """(stop) => { const w = window.jupyterapp.shell.currentWidget;
    return w.content.widgets.slice(0, stop + 1).map(c => c.model.type === 'code' ? c.model.outputs.toJSON() : []); }"""


def printed_errors(outputs: list) -> list:
    """Every error output, and every stderr line that says error or traceback, of the cells run."""
    found = []
    for i, cell in enumerate(outputs):
        for out in cell:
            if out.get("output_type") == "error":
                found.append(f"cell {i}: {out.get('ename')}: {out.get('evalue')}")
            elif out.get("output_type") == "stream" and out.get("name") == "stderr":
                text = "".join(out.get("text", ""))
                found += [f"cell {i}: {line}" for line in text.splitlines()
                          if "error" in line.lower() or "traceback" in line.lower()]
    return found


def check_notebook(page, base: str, token: str, out: Path, result: dict) -> None:
    page.goto(f"{base}/lab/tree/{NOTEBOOK}?token={token}")
    page.wait_for_function(NOTEBOOK_JS, timeout=120_000)
    page.wait_for_function("() => { const w = window.jupyterapp.shell.currentWidget;"
                           " return w.sessionContext.session && w.sessionContext.session.kernel; }", timeout=120_000)
    index = page.evaluate(PANEL_INDEX_JS, PANEL_CELL)
    assert index >= 0, f"{NOTEBOOK}: no cell with {PANEL_CELL!r}"
    page.evaluate(f"() => {{ window.jupyterapp.shell.currentWidget.content.activeCellIndex = {index}; }}")
    page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-above')")
    page.wait_for_function(EXECUTED_JS, arg=index - 1, timeout=600_000, polling=1000)
    page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-cell')")
    page.wait_for_function(EXECUTED_JS, arg=index, timeout=300_000, polling=1000)
    cell = page.locator(".jp-Notebook .jp-Cell").nth(index)
    cell.scroll_into_view_if_needed()
    view = cell.locator("iframe").last
    view.wait_for(timeout=120_000)
    time.sleep(8)  # the remote view's first picture
    first = page.locator(".jp-Notebook .jp-OutputArea-output iframe").first  # a gallery with titles
    first.scroll_into_view_if_needed()
    first.screenshot(path=str(out / "first_view.png"))
    cell.scroll_into_view_if_needed()
    view.screenshot(path=str(out / "panel_before.png"))
    handle = cell.locator(".widget-slider .noUi-handle").first
    readout = cell.locator(".widget-readout").first
    before = readout.inner_text()
    box = handle.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 60, box["y"] + box["height"] / 2, steps=8)
    page.mouse.up()
    wait_for(lambda: readout.inner_text() != before, 20, "the slider's value to change")
    time.sleep(8)  # the kernel re-poses the body and the view streams the new picture
    view.screenshot(path=str(out / "panel_after.png"))
    a, b = picture(out / "panel_before.png"), picture(out / "panel_after.png")
    changed = float((np.abs(a - b).max(-1) > 30).mean()) if a.shape == b.shape else 1.0
    errors = printed_errors(page.evaluate(OUTPUTS_JS, index))
    result["notebook"] = {"slider": f"z0 {before} -> {readout.inner_text()}", "view_pixels_changed": changed,
                          "errors_printed": errors, "ok": changed > 0.005 and not errors}

    page.evaluate("() => window.jupyterapp.commands.execute('docmanager:save')")
    time.sleep(3)
    page.reload()
    page.wait_for_function(NOTEBOOK_JS, timeout=120_000)
    time.sleep(5)
    outputs = page.locator(".jp-Notebook .jp-OutputArea-output")
    texts = [outputs.nth(i).inner_text() for i in range(outputs.count())]
    as_text = [t for t in texts if "Widget object" in t or "trame_pyvista" in t]
    images = page.locator(".jp-Notebook .jp-OutputArea-output img").count()
    panel = page.locator(".jp-Notebook .jp-Cell").nth(index)
    panel.scroll_into_view_if_needed()
    time.sleep(2)
    panel.screenshot(path=str(out / "reloaded_panel.png"))
    result["reload"] = {"views_shown_as_text": len(as_text), "images": images, "ok": not as_text and images > 0}


def check_scene(page, scene: Path, out: Path, result: dict) -> None:
    page.goto(scene.resolve().as_uri())
    page.wait_for_selector("canvas", timeout=60_000)
    time.sleep(5)
    page.screenshot(path=str(out / "scene.png"))
    shot = picture(out / "scene.png")
    background = np.median(shot.reshape(-1, 3), axis=0)
    covered = float((np.abs(shot - background).max(-1) > 30).mean())  # share of pixels that are not background
    captions = page.locator("#zpt-captions").inner_text() if page.locator("#zpt-captions").count() else ""
    result["scene"] = {"file": str(scene), "drawn_pixels": covered, "captions": captions,
                       "ok": covered > 0.01 and bool(captions.strip())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(REPO / "out" / "browser"))
    parser.add_argument("--scene", default=str(REPO / "out" / "demo" / "scene.html"))
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = parser.parse_args(argv)
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("browser check: playwright is missing: pip install playwright (it drives the system's chromium)",
              file=sys.stderr)
        return 2
    if not Path(args.chromium).is_file():
        print(f"browser check: no chromium at {args.chromium}: apt-get install chromium", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"chromium": subprocess.run([args.chromium, "--version"], capture_output=True, text=True).stdout.strip()}
    with tempfile.TemporaryDirectory() as root, open(out / "lab.log", "w") as log:
        shutil.copy(REPO / "notebooks" / NOTEBOOK, root)  # Lab saves into the copy, never into the course
        port, token = free_port(), secrets.token_hex(16)
        lab = start_lab(Path(root), port, token, log)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=args.chromium, args=["--no-sandbox"])
                page = browser.new_page(viewport={"width": 1400, "height": 1000})
                wait_for(lambda: _answers(port), 120, "JupyterLab to start")
                for name, check in (("notebook", lambda: check_notebook(page, f"http://127.0.0.1:{port}", token,
                                                                        out, result)),
                                    ("scene", lambda: check_scene(page, Path(args.scene), out, result))):
                    try:
                        check()
                    except Exception as err:  # a check that could not run has failed; the next still runs
                        result.setdefault(name, {})["ok"] = False
                        result[name]["failure"] = f"{type(err).__name__}: {err}"
                browser.close()
        finally:
            lab.terminate()
            lab.wait(30)
    checks = [k for k in ("notebook", "reload", "scene") if k in result]
    result["ok"] = all(result[k]["ok"] for k in checks)
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    for k in checks:
        print(f"{'ok    ' if result[k]['ok'] else 'FAILED'} {k}: " +
              ", ".join(f"{key} {value}" for key, value in result[k].items() if key != "ok"))
    print(f"pictures and result.json in {out}")
    return 0 if result["ok"] else 1


def _answers(port: int) -> bool:
    import urllib.request

    try:
        urllib.request.urlopen(f"http://127.0.0.1:{port}/api", timeout=2)
        return True
    except OSError:
        return False


if __name__ == "__main__":
    sys.exit(main())
