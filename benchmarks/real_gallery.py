"""A picture per real character: at rest | GT | ours | skinning transfer, one frame of its own clip.

For every rigged humanoid of the developer set with clips (``zpt_lib.evaluate.REAL_HUMANOIDS``, the
`real` suite of ``zpt eval``): its first clip with "walk" in its name (else its first clip), the
middle frame; the character is given without its rig, as in the evaluation, and the GT is its own
skinning. Each mesh is turned 50 degrees about the vertical so motion in depth shows. The PMD of
that one frame is printed under each result. Writes ``benchmarks/results/real_gallery.png``.

    python benchmarks/real_gallery.py
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

OUT = ROOT / "benchmarks" / "results" / "real_gallery.png"
TURN_DEGREES = -50.0


def main() -> int:
    import numpy as np
    from tqdm.auto import tqdm

    from data_gen.bodies import anny_model  # noqa: F401  (Anny before any 3D view: REFERENCE.md)
    from zpt_lib import viz
    from zpt_lib.baselines import SkinningTransfer
    from zpt_lib.evaluate import Context, posed_by_methods, real_characters, real_frames, without_rig
    from zpt_lib.metrics import pmd
    from zpt_lib.pipeline import load_models, prepare

    models = load_models()
    ctx = Context(models, None, SkinningTransfer.from_subject(models.driving_body))
    items, titles = [], []
    for character in tqdm(real_characters(), desc="real characters"):
        rig = character.meta["rig"]
        clips = list(rig.clips)
        if not clips:
            continue
        clip = next((c for c in clips if "walk" in c.lower()), clips[0])
        truth, codes = real_frames(character, clip, [rig.clip_duration(clip) / 2], models.prior)
        bare = without_rig(character)
        posed = posed_by_methods(ctx, bare, codes, ("ours", "skinning_transfer"), {"ours": prepare(bare, models)})
        label = f"{character.name[:22]} | {clip.split('|')[-1][:14]}"
        for vertices, title in ((character.vertices, f"{label}: rest"), (truth[0], "GT: its own rig"),
                                (posed["ours"][0], f"ours, PMD {pmd(posed['ours'], truth):.1f}"),
                                (posed["skinning_transfer"][0], f"skinning transfer, {pmd(posed['skinning_transfer'], truth):.1f}")):
            items.append((viz.turned(vertices, TURN_DEGREES), character.faces, None))
            titles.append(title)
    viz.gallery(items, path=OUT, titles=titles, columns=4, tile=(260, 330))
    print("wrote", OUT, f"({len(items) // 4} characters)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
