"""Exploration behind zpt_lib.ttt.TTTConfig's defaults: step size, tuned heads and layers, samples.

5 unseen stylized test characters (every 2nd of the first 10) x 6 held-out clip frames, the shipped
models; PMD / ELS after TTT and seconds per pair (TTT of the 6 frames batched + deformation, the
machine's torch threads). Prints a line per setting; each setting is a JSON object of TTTConfig
fields over its defaults (a list is given as a JSON list). The recorded runs:
benchmarks/results/ttt_sweep.txt.

    python benchmarks/ttt_sweep.py '{"layers": null}' '{"layers": 2, "lr": 0.002}'
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402


def main(argv=None):
    import torch

    from data_gen import stylized as sty
    from data_gen.poses import euler_to_rotmat
    from zpt_lib import ttt as T
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character
    from zpt_lib.train import held_out_clip_poses

    settings = [json.loads(a) for a in (sys.argv[1:] if argv is None else argv)] or [{}]
    torch.manual_seed(0)
    models = load_models()
    frames = held_out_clip_poses(1)
    rotations = euler_to_rotmat(frames[np.linspace(0, len(frames) - 1, 6).round().astype(int)]).float().numpy()
    codes = encode(models.prior, rotations)
    characters = [sty.make_stylized(sty.sample_recipe(s, "test")) for s in sty.pool_seeds("test", 10)[::2]]
    prepared = [prepare(c, models) for c in characters]
    truths = [pose_character(c, rotations) for c in characters]

    def score(posed_per_character):
        return (np.mean([pmd(p, g) for p, g in zip(posed_per_character, truths)]),
                np.mean([els(p, g, c.faces) for p, g, c in zip(posed_per_character, truths, characters)]))

    print("no TTT  PMD %.3f ELS %.4f" % score([T.deform_with(models.field, p.subject, codes) for p in prepared]))
    for change in settings:
        cfg = replace(T.TTTConfig(), **{k: tuple(v) if isinstance(v, list) else v for k, v in change.items()})
        start, posed = time.perf_counter(), []
        for p in prepared:
            params, _ = T.fine_tune(models.field, p.subject, models.driving_body, codes, cfg)
            posed.append(T.deform_with(models.field, p.subject, codes, params))
        seconds = (time.perf_counter() - start) / len(prepared) / len(codes)
        print(json.dumps(change), "PMD %.3f ELS %.4f  %.2f s/pair" % (*score(posed), seconds), flush=True)


if __name__ == "__main__":
    main()
