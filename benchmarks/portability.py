"""How much the notebooks' printed numbers move between machines, thread counts and CPU kernels.

Executes every notebook under each setting (``OMP_NUM_THREADS=1``, ``=2``, ``ATEN_CPU_CAPABILITY=default``;
quick profile) into ``out/portability/<setting>/`` and compares each code cell's text output with the
output recorded in ``notebooks/`` (which may come from another CPU). Per cell it reports whether the
words differ and the largest relative change of a printed number; per run, how many cells nbval
compares (those not marked ``# NBVAL_IGNORE_OUTPUT``) came out different: 0 is what ``make test``
needs on any machine. The measured spreads are what the notebooks' ``check_near`` tolerances rest on.

    python benchmarks/portability.py                      # run all settings, then compare (~25 min)
    python benchmarks/portability.py --reuse              # compare runs already in out/portability/
    python benchmarks/portability.py --runs amd=DIR ...   # compare folders of executed notebooks
    python benchmarks/portability.py --recorded DIR ...   # ... against another recording than notebooks/
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._record import record  # noqa: E402

NOTEBOOKS = ROOT / "notebooks"
SETTINGS = {
    "omp1": {"OMP_NUM_THREADS": "1"},
    "omp2": {"OMP_NUM_THREADS": "2"},
    "aten_default": {"ATEN_CPU_CAPABILITY": "default"},
}
NUMBER = re.compile(r"[-+]?\d+(?:,\d{3})*(?:\.\d+)?(?:[eE][-+]?\d+)?")


def cell_texts(path: Path) -> list[tuple[bool, str]]:
    """(compared by nbval, text output) of every code cell."""
    nb = json.loads(path.read_text())
    out = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        source = "".join(cell["source"])
        compared = "NBVAL_IGNORE_OUTPUT" not in source and "NBVAL_SKIP" not in source
        texts = []
        for o in cell.get("outputs", []):
            if o["output_type"] == "stream":
                texts.append("".join(o["text"]))
            elif "data" in o and "text/plain" in o["data"] and "image/png" not in o["data"]:
                texts.append("".join(o["data"]["text/plain"]))
        out.append((compared, "".join(texts)))
    return out


def compare(recorded: str, run: str) -> dict:
    """Whether the words differ, and the largest relative change of a number."""
    words_a, words_b = NUMBER.sub("#", recorded), NUMBER.sub("#", run)
    nums_a, nums_b = NUMBER.findall(recorded), NUMBER.findall(run)
    if words_a != words_b or len(nums_a) != len(nums_b):
        return {"same": False, "words_differ": True, "max_rel_change": None}
    worst = 0.0
    for a, b in zip(nums_a, nums_b):
        x, y = float(a.replace(",", "")), float(b.replace(",", ""))
        if x != y:
            worst = max(worst, abs(x - y) / max(abs(x), 1e-12))
    return {"same": recorded == run, "words_differ": False, "max_rel_change": worst}


def execute(setting: str, env: dict, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    run_env = {**os.environ, "ZPT_PROFILE": "quick", **env}
    for nb in sorted(NOTEBOOKS.glob("*.ipynb")):
        print(f"[{setting}] {nb.name}", flush=True)
        subprocess.run([sys.executable, "-m", "jupyter", "nbconvert", "--to", "notebook", "--execute",
                        "--ExecutePreprocessor.timeout=1800", "--output-dir", str(out_dir), nb.name],
                       cwd=NOTEBOOKS, env=run_env, check=True, capture_output=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", nargs="*", default=None, help="NAME=DIR of executed notebooks to compare")
    ap.add_argument("--reuse", action="store_true", help="compare the runs in out/portability/ without running")
    ap.add_argument("--recorded", type=Path, default=NOTEBOOKS,
                    help="the recorded notebooks to compare with (default: notebooks/)")
    ap.add_argument("--label", default="notebooks/ as committed", help="what the recorded notebooks are (machine, commit)")
    ap.add_argument("--name", default="portability", help="results file name (benchmarks/results/NAME.json)")
    args = ap.parse_args(argv)
    runs = dict(r.split("=", 1) for r in args.runs) if args.runs else {
        name: str(ROOT / "out" / "portability" / name) for name in SETTINGS}
    if not args.runs and not args.reuse:
        for name, env in SETTINGS.items():
            execute(name, env, Path(runs[name]))

    per_run, cells = {}, []
    for name, folder in runs.items():
        differing_compared, worst_ignored = 0, 0.0
        for nb in sorted(args.recorded.glob("*.ipynb")):
            recorded, ran = cell_texts(nb), cell_texts(Path(folder) / nb.name)
            for i, ((compared, a), (_, b)) in enumerate(zip(recorded, ran), start=1):
                c = compare(a, b)
                if c["same"]:
                    continue
                differing_compared += compared
                if c["max_rel_change"] is not None:
                    worst_ignored = max(worst_ignored, c["max_rel_change"])
                cells.append({"run": name, "notebook": nb.name, "code_cell": i, "compared_by_nbval": compared, **c})
        per_run[name] = {"differing_compared_cells": differing_compared,
                         "max_rel_change_in_ignored_cells": worst_ignored}
    for row in cells:
        change = "words differ" if row["words_differ"] else f"numbers up to {100 * row['max_rel_change']:.1f}%"
        flag = "COMPARED" if row["compared_by_nbval"] else "ignored "
        print(f"{row['run']:13s} {row['notebook']:34s} cell {row['code_cell']:2d}  {flag}  {change}")
    for name, r in per_run.items():
        print(f"{name}: {r['differing_compared_cells']} compared cells differ from the recorded outputs; "
              f"largest change of a number in an ignored cell {100 * r['max_rel_change_in_ignored_cells']:.1f}%")
    record(args.name, {"recorded": f"{args.recorded} ({args.label})", "runs": {n: {"folder": str(f), **per_run[n]}
                                                                 for n, f in runs.items()}, "cells": cells})
    return 0 if all(r["differing_compared_cells"] == 0 for r in per_run.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
