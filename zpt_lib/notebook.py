"""What every course notebook runs first, and how it checks the numbers that vary by machine.

The same notebook run on two CPUs prints slightly different floats: a shape fit, a pose field or a
test-time training run goes through thousands of floating-point sums whose order depends on the BLAS
kernel (AVX2, AVX-512, ...) and the thread count. Measured on the course (``make test-portability``,
README): a single pair's PMD moves by up to about 7% between an AMD EPYC and an Intel Xeon; suite means
and counts much less. So a notebook

* fixes what is cheap to fix: the thread count, the seeds and deterministic algorithms (:func:`setup`);
* prints machine-dependent numbers in cells marked ``# NBVAL_IGNORE_OUTPUT`` (nbval does not compare
  them digit by digit) and checks them with :func:`check_near`, a tolerance set from measurement, so
  the cell still fails when a number is wrong.
"""

from __future__ import annotations

import math

#: Threads the notebooks use: the course's 2-core laptop. Fixed, so a 16-core machine sums in the same
#: order as the one that recorded the notebooks.
NOTEBOOK_THREADS = 2


def setup(threads: int = NOTEBOOK_THREADS, seed: int = 0) -> None:
    """Fix the thread count, the seeds (Python, numpy, torch) and ask torch for deterministic algorithms."""
    import random

    import numpy as np
    import torch

    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    keep_3d_views_offline()
    keep_pictures_of_live_views()
    fold_view_toolbars()


def keep_3d_views_offline() -> None:
    """Keep pyvista's trame views (``make lab``) from reaching for the internet. The views render on
    the kernel's side and stream pictures; trame-pyvista also starts, when it is installed, the
    browser-side VTK.wasm renderer, whose first use downloads a WebAssembly bundle from Kitware's
    servers: offline, the kernel's first 3D view printed a 70-line traceback. The course never uses
    that renderer, so its module is made unimportable, which trame-pyvista treats as not installed."""
    import sys

    sys.modules.setdefault("trame.widgets.vtklocal", None)  # None: "import" raises ImportError


def keep_pictures_of_live_views() -> None:
    """A live 3D view (``make lab``) is a widget, and a widget lives only as long as its kernel: a
    saved notebook opened again showed its views as text (``<trame_pyvista.jupyter.Widget object>``)
    where nbval's recording has pictures. So each live view also carries a PNG of its first picture
    in its output, which JupyterLab shows wherever the widget itself cannot be shown."""
    try:
        from trame_pyvista.jupyter import Widget
    except ImportError:  # no live views here (nbval, the tests: the static backend)
        return
    if getattr(Widget._repr_mimebundle_, "adds_a_picture", False):
        return
    widget_only = Widget._repr_mimebundle_

    def with_picture(self, **kwargs):
        bundle = widget_only(self, **kwargs)  # the data, or (data, metadata)
        data = bundle[0] if isinstance(bundle, tuple) else bundle
        data["image/png"] = png_of(self.viewer.plotter)
        return bundle

    with_picture.adds_a_picture = True
    Widget._repr_mimebundle_ = with_picture


def fold_view_toolbars() -> None:
    """A live 3D view's toolbar, open, covered the titles over the characters (``viz.add_titles``):
    start it folded into one button (trame-pyvista's ``collapse_menu``) in every view."""
    try:
        from trame_pyvista.jupyter import show_trame
    except ImportError:
        return
    show_trame.__kwdefaults__["collapse_menu"] = True


def png_of(plotter) -> str:
    """The plotter's current picture as base64 PNG text (a notebook output's ``image/png``)."""
    import base64
    import io

    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(plotter.screenshot(return_img=True)).save(buffer, format="PNG")
    return base64.b64encode(buffer.getvalue()).decode("ascii")


#: How far a machine-dependent number may move from the recorded one, per kind: (relative, absolute).
#: About twice the largest change measured between machines (``python benchmarks/portability.py``:
#: an AMD EPYC against an Intel Xeon, 1 against 2 threads, the portable against the AVX-512 kernels;
#: ``benchmarks/results/portability.json``), so that a wrong result still fails.
TOLERANCES = {
    "pmd": (0.05, 0.0),        # PMD of the pose field alone or of a baseline: measured up to 2.0%
    "pmd_ttt": (0.15, 0.0),    # PMD after test-time training, which amplifies rounding: up to 7%
    "els": (0.0, 0.02),        # ELS: up to 0.010
    "percent": (0.0, 1.5),     # part accuracy and other shares, in points: up to 0.4 (1 point once rounded)
    "recall": (0.0, 3.0),      # the share of one small part's vertices found (a head's few hundred): 81.2 on
                               # an AMD EPYC where an Intel Xeon recorded 82.9
    "count": (0.03, 1.0),      # vertices of a reconstruction, Adam steps: up to 0.9%
    "evaluations": (0.1, 2.0),  # loss evaluations of an L-BFGS fit (its line search's choices): 75 on an AMD
                                # EPYC where an Intel Xeon recorded 78 (3.8%)
    "fit": (0.0, 0.02),        # occupancy IoU and loss of a shape fit: up to 0.01
    "cm": (0.0, 0.3),          # distances in cm on a 1 m character (joints found): up to 0.1
}


def check_near(value, recorded, kind: str | None = None, *, rel: float = 0.0, tol: float = 0.0,
               what: str = "the value") -> None:
    """Raise ``AssertionError`` unless ``value`` is within tolerance of ``recorded``.

    ``recorded`` is what the notebook printed when it was recorded; ``kind`` picks a tolerance from
    :data:`TOLERANCES` (measured machine-to-machine spread with a margin); ``rel`` and ``tol`` set one
    directly. The allowed distance is the larger of ``tol`` and ``rel * |recorded|``.
    """
    if kind is not None:
        rel, tol = TOLERANCES[kind]
    value, recorded = float(value), float(recorded)
    allowed = max(tol, rel * abs(recorded))
    if not (math.isfinite(value) and abs(value - recorded) <= allowed):
        raise AssertionError(f"{what} is {value:.4g}, expected {recorded:.4g} +- {allowed:.2g} "
                             "(the tolerance covers machine-to-machine differences; this is more)")


# ---------------------------------------------------------------------------------------------
# The student edition: the course notebooks without their solutions
# ---------------------------------------------------------------------------------------------

#: Cell tags of an exercise (nbformat ``metadata.tags``): the stub the learner fills in, the cell
#: that checks it, and the solution cells (collapsed, in a Solutions section at the end).
EXERCISE_TAG, CHECK_TAG, SOLUTION_TAG = "exercise", "check", "solution"


def has_tag(cell: dict, tag: str) -> bool:
    return tag in cell.get("metadata", {}).get("tags", [])


def student_edition(notebook: dict) -> dict:
    """The student's copy of a course notebook (nbformat JSON as a dict): every cell tagged
    ``solution`` removed, and every output and execution count cleared, so that the learner runs
    it and fills in each stub (tagged ``exercise``) until its check cell says "Correct!"."""
    import copy

    student = copy.deepcopy(notebook)
    student["cells"] = [cell for cell in student["cells"] if not has_tag(cell, SOLUTION_TAG)]
    for cell in student["cells"]:
        if cell["cell_type"] == "code":
            cell["outputs"], cell["execution_count"] = [], None
    return student


def write_student_edition(notebooks_dir, out_dir) -> list:
    """The student edition of every ``*.ipynb`` in ``notebooks_dir``, written to ``out_dir``
    (each file whole or not at all). Returns the paths written."""
    import json
    from pathlib import Path

    from zpt_lib.io import atomic_path

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for path in sorted(Path(notebooks_dir).glob("*.ipynb")):
        student = student_edition(json.loads(path.read_text(encoding="utf-8")))
        with atomic_path(out_dir / path.name) as tmp:
            Path(tmp).write_text(json.dumps(student, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        written.append(out_dir / path.name)
    return written
