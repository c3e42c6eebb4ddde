"""A new character's ``prepare``: the rest estimate beside the shape fit, against one after the other.

``zpt_lib.pipeline.prepare`` runs the rest estimate (``zpt_lib.rest.estimate_rest``) in a thread
while the shape code is fitted (``zpt_lib.shape.fit_character``): the two need nothing from each
other, and both are loops of small tensor steps that keep two cores only partly busy. This
measures it on stylized *validation* characters (a new cache folder for every run, so nothing is
read back): ``prepare`` as it is, and the reference, the same calls one after the other in the
same process (interleaved, so machine noise falls on both alike). It also checks that the two
give the same code, parts and rest.

    python benchmarks/prepare_overlap.py [--characters 6] [--repeats 3]

Result: ``benchmarks/results/prepare_overlap.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def one_after_the_other(character, models):
    """The reference: what ``prepare`` did before, the fit, then the rest estimate."""
    from zpt_lib.rest import estimate_rest
    from zpt_lib.shape import fit_character
    from zpt_lib.ttt import make_subject

    fit = fit_character(models.shape, character, init=models.shape_codes)
    make_subject(models.field, character.vertices, character.faces, fit.code, parts=fit.parts)
    rest = estimate_rest(character.vertices, character.faces, models.driving_body, models.prior)
    return fit.code, fit.parts, rest


def overlapped(character, models):
    from zpt_lib.pipeline import prepare

    ready = prepare(character, models)
    return ready.code, ready.parts, ready.rest


def timed(run, character, models):
    """Seconds of one run in a new, empty cache folder, and what it returned."""
    saved = os.environ.get("ZPT_CACHE_DIR")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["ZPT_CACHE_DIR"] = cache
        try:
            start = time.perf_counter()
            out = run(character, models)
            return time.perf_counter() - start, out
        finally:
            if saved is None:
                os.environ.pop("ZPT_CACHE_DIR")
            else:
                os.environ["ZPT_CACHE_DIR"] = saved


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    import torch

    from benchmarks.shape_fit import validation_characters
    from zpt_lib.evaluate import without_rig
    from zpt_lib.metrics import paired_difference
    from zpt_lib.pipeline import load_models

    models = load_models()
    characters = [without_rig(c) for c in validation_characters(args.characters)]
    timed(overlapped, characters[0], models)  # warm up: first calls, lazy imports
    rows = []
    for character in characters:
        seconds = {"one_after_the_other": [], "overlapped": []}
        for _ in range(args.repeats):
            (s_ref, ref), (s_new, new) = (timed(one_after_the_other, character, models),
                                          timed(overlapped, character, models))
            seconds["one_after_the_other"].append(s_ref)
            seconds["overlapped"].append(s_new)
        same = {"code": float(np.abs(ref[0] - new[0]).max()), "parts": float((ref[1] != new[1]).mean()),
                "rest_directions": float(np.abs(ref[2].directions - new[2].directions).max())}
        rows.append({"character": character.name, "vertices": character.n_vertices, "seconds": seconds,
                     "median": {k: statistics.median(v) for k, v in seconds.items()}, "largest_difference": same})
        print(f"{character.name} ({character.n_vertices} vertices): one after the other "
              f"{rows[-1]['median']['one_after_the_other']:.2f} s, overlapped {rows[-1]['median']['overlapped']:.2f} s; "
              f"largest differences {same}")
    saved = paired_difference([r["median"]["overlapped"] for r in rows], [r["median"]["one_after_the_other"] for r in rows])
    written = record("prepare_overlap", {
        "pool": "stylized validation characters, rigs removed", "characters": args.characters, "repeats": args.repeats,
        "torch_threads": torch.get_num_threads(), "per_character": rows,
        "overlapped_minus_one_after_the_other_seconds": saved})
    print(f"overlapped - one after the other: {saved['mean']:+.2f} s [{saved['interval'][0]:+.2f}, "
          f"{saved['interval'][1]:+.2f}] over characters; written {written}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
