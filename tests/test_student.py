"""The two editions of the course: the solved one (nbval runs it) keeps each solution collapsed in a
Solutions section at the end; the student one (``make student``) has no solution left and runs
up to its first exercise."""

import json
import os
from pathlib import Path

import pytest

from zpt_lib.config import REPO_ROOT
from zpt_lib.notebook import CHECK_TAG, EXERCISE_TAG, SOLUTION_TAG, has_tag, student_edition, write_student_edition

NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("*.ipynb"))
#: The exercises on the method's core (issue: at least four), by the function the learner writes.
CORE = {"02_shape_decoder": ["my_fit_code"], "03_part_segmentation": ["my_part_loss"],
        "05_test_time_training": ["my_volume_loss", "my_driving_loss", "my_fine_tune"]}


def _load(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _source(cell) -> str:
    return "".join(cell["source"])


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_solved_edition_keeps_its_solutions_collapsed_at_the_end(path):
    cells = _load(path)["cells"]
    solutions = [i for i, c in enumerate(cells) if has_tag(c, SOLUTION_TAG)]
    stubs = [i for i, c in enumerate(cells) if has_tag(c, EXERCISE_TAG)]
    if path.stem == "00_overview":
        assert not stubs and not solutions
        return
    assert stubs, "every lesson has an exercise"
    assert solutions == list(range(solutions[0], len(cells))), "the solutions close the notebook"
    assert _source(cells[solutions[0]]).startswith("## Solutions")
    for i in stubs:
        assert i < solutions[0] and has_tag(cells[i + 1], CHECK_TAG), "each stub is followed by its check"
    for i in solutions:
        if cells[i]["cell_type"] == "code":
            assert cells[i]["metadata"]["jupyter"]["source_hidden"] is True
    solved = " ".join(_source(cells[i]) for i in solutions)
    for name in CORE.get(path.stem, []):
        assert any(f"def {name}(" in _source(cells[i]) for i in stubs), name
        assert f"def {name}(" in solved, name


def test_the_student_edition_has_no_solution_left(tmp_path):
    written = write_student_edition(REPO_ROOT / "notebooks", tmp_path)
    assert [p.name for p in written] == [p.name for p in NOTEBOOKS]
    for solved_path, student_path in zip(NOTEBOOKS, written):
        solved, student = _load(solved_path), _load(student_path)
        solutions = [_source(c) for c in solved["cells"] if has_tag(c, SOLUTION_TAG) and c["cell_type"] == "code"]
        assert not any(has_tag(c, SOLUTION_TAG) for c in student["cells"])
        assert not any(_source(c) in solutions for c in student["cells"])
        assert sum(has_tag(c, EXERCISE_TAG) for c in student["cells"]) == \
            sum(has_tag(c, EXERCISE_TAG) for c in solved["cells"])
        assert all(not c.get("outputs") for c in student["cells"] if c["cell_type"] == "code")
    assert student_edition(_load(NOTEBOOKS[0])) == student_edition(student_edition(_load(NOTEBOOKS[0])))


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p.stem != "00_overview"], ids=lambda p: p.stem)
def test_the_student_edition_runs_up_to_its_first_exercise(path, monkeypatch):
    """Every cell before the first stub, and the stub itself, runs without error in a fresh kernel
    (the check after it then says "Not yet")."""
    import nbformat
    from nbclient import NotebookClient

    for name, value in {"PYVISTA_OFF_SCREEN": "true", "PYVISTA_JUPYTER_BACKEND": "static",
                        "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow", "ZPT_PROFILE": "quick",
                        "ANNY_CACHE_DIR": str(REPO_ROOT / ".cache" / "anny")}.items():
        monkeypatch.setenv(name, os.environ.get(name, value))
    student = student_edition(_load(path))
    first = next(i for i, c in enumerate(student["cells"]) if has_tag(c, EXERCISE_TAG))
    student["cells"] = student["cells"][:first + 2]  # up to the stub and its check
    notebook = nbformat.reads(json.dumps(student), as_version=4)  # as read from a file: sources as strings
    NotebookClient(notebook, timeout=1200, kernel_name="python3",
                   resources={"metadata": {"path": str(REPO_ROOT / "notebooks")}}).execute()
    said = "".join(o.get("text", "") for o in notebook.cells[-1].outputs)
    assert "Not yet" in said, said
