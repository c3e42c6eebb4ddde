"""The course runs from a plain clone on any CPU: nothing outside the repository, machine-dependent
numbers checked by tolerance instead of digit by digit."""

import json
import re
from pathlib import Path

import pytest

from zpt_lib.config import REALDATA
from zpt_lib.notebook import NOTEBOOK_THREADS, check_near, setup

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))


def code_cells(path):
    return ["".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebooks_need_and_cite_nothing_outside_the_repository(path):
    text = path.read_text()
    assert "shared/" not in text
    assert not re.search(r"REFERENCE\.md|DESIGN\.md|design section", text)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_tolerance_checks_sit_in_cells_nbval_does_not_compare(path):
    """A check_near cell prints a machine-dependent number: comparing it digit by digit would fail elsewhere."""
    for source in code_cells(path):
        if "check_near(" in source:
            assert source.startswith("# NBVAL_IGNORE_OUTPUT"), source[:200]


def test_every_notebook_that_computes_calls_setup_first():
    for path in NOTEBOOKS:
        cells = code_cells(path)
        if any("import torch" in c or "load_models" in c for c in cells):
            first = next(i for i, c in enumerate(cells) if "setup()" in c)
            assert first <= 1, f"{path.name}: setup() must run in the first cells"


def test_the_real_characters_are_in_the_repository_with_their_licences():
    files = [p for p in REALDATA.rglob("*") if p.suffix in (".glb", ".gltf", ".bvh")]
    assert len(files) >= 17
    for p in files:
        assert (p.parent / "LICENSE.md").is_file(), f"{p} has no LICENSE.md beside it"


def test_no_code_reads_the_shared_folder():
    for folder in ("zpt_lib", "data_gen", "tests", "benchmarks", "scripts"):
        for p in (REPO / folder).rglob("*.py"):
            if p == Path(__file__).resolve():
                continue
            assert '"shared"' not in p.read_text(), f"{p} reads the team's shared folder"


def test_check_near_accepts_within_tolerance_and_fails_outside():
    check_near(2.61, 2.77, rel=0.1, what="PMD")
    check_near(0.5, 0.0, tol=0.5)
    with pytest.raises(AssertionError, match="PMD is 3.5"):
        check_near(3.5, 2.77, rel=0.1, what="PMD")
    with pytest.raises(AssertionError):
        check_near(float("nan"), 1.0, rel=10.0)


def test_setup_fixes_the_thread_count():
    import torch

    before = torch.get_num_threads()
    try:
        setup(threads=1)
        assert torch.get_num_threads() == 1 and torch.are_deterministic_algorithms_enabled()
        setup()
        assert torch.get_num_threads() == NOTEBOOK_THREADS
    finally:
        torch.set_num_threads(before)
        torch.use_deterministic_algorithms(False)


def test_check_near_kinds():
    check_near(1.91, 2.05, "pmd_ttt", what="PMD")
    with pytest.raises(AssertionError):
        check_near(1.91, 2.05, "pmd", what="PMD")  # 7% is more than the pose field alone varies
    with pytest.raises(KeyError):
        check_near(1.0, 1.0, "no such kind")
