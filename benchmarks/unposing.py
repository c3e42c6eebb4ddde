"""What un-posing does to a mesh (``prepare(rest="unpose")``, #18 item 2): each real humanoid of the
``real`` suite at its rest and un-posed to a T-pose by the body fitted to it, side by side, with how
much the un-posing stretched its edges (the share of edges more than 1.5 x or less than 0.67 x their
length at rest, and the 99th percentile of the stretch), un-posed by the carried weights (the default,
pictured) and by inpainted ones (:func:`zpt_lib.joint_fit.inpainted_weights`).

Un-posing moves every vertex by the inverse of its blended skin transform, with the weights carried
over from the fitted body by distance (:func:`zpt_lib.joint_fit.carried_weights`). Where an arm hangs
against the body, the torso's vertices next to it take some of the arm's weights and the arm's some of
the torso's, and lifting the arm tears both: the edges between them stretch. This is what the picture
shows and the numbers measure. It reads the real suite's characters (the test), for the report only:
nothing is chosen from it.

    python benchmarks/unposing.py

Writes ``benchmarks/results/unposing.json`` and ``benchmarks/results/unposing.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._record import RESULTS, record  # noqa: E402

TURN_DEGREES = -30.0
#: an edge this many times longer (or this many times shorter) than at rest counts as torn
TORN = 1.5


def edge_stretch(vertices, moved, faces) -> dict:
    """How un-posing changed the mesh's edge lengths: the share of edges longer than ``TORN`` x or
    shorter than 1 / ``TORN`` x their rest length, and the 50th and 99th percentiles of the ratio."""
    edges = np.unique(np.sort(np.asarray(faces)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    rest = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    after = np.linalg.norm(moved[edges[:, 0]] - moved[edges[:, 1]], axis=1)
    ratio = after[rest > 0] / rest[rest > 0]
    return {"edges": int(len(ratio)), "torn_share": float(np.mean((ratio > TORN) | (ratio < 1 / TORN))),
            "ratio_median": float(np.median(ratio)), "ratio_p99": float(np.percentile(ratio, 99))}


def main() -> int:
    from tqdm.auto import tqdm

    from data_gen.bodies import anny_model  # noqa: F401  (Anny before any 3D view: REFERENCE.md)
    from zpt_lib import viz
    from zpt_lib.evaluate import real_characters, real_suite, without_rig
    from zpt_lib.pipeline import load_models, prepare

    models = load_models()
    rows, items, titles = [], [], []
    for character in tqdm(real_characters(real_suite(models)), desc="real characters"):
        bare = without_rig(character)
        undone = prepare(bare, models, rest="unpose")
        inpainted = prepare(bare, models, rest="unpose", unpose={"weights": "inpainted"})
        arms = undone.undone_rest.upper_arm_degrees()
        row = {"character": character.name, "vertices": int(bare.n_vertices),
               "upper_arms_degrees_read": [round(arms["Left"], 1), round(arms["Right"], 1)],
               "limbs_undone": undone.undone_rest.turned(models.prior),
               **edge_stretch(bare.vertices, undone.subject.vertices, bare.faces),
               "inpainted": edge_stretch(bare.vertices, inpainted.subject.vertices, bare.faces)}
        rows.append(row)
        tqdm.write(f"{character.name[:28]:28s} arms {row['upper_arms_degrees_read']}  torn edges "
                   f"{100 * row['torn_share']:5.1f}%  p99 stretch {row['ratio_p99']:.2f}  with inpainted weights "
                   f"{100 * row['inpainted']['torn_share']:5.1f}%")
        for vertices, title in ((bare.vertices, f"{character.name[:22]}: rest"),
                                (undone.subject.vertices, f"un-posed, {100 * row['torn_share']:.1f}% edges torn")):
            items.append((viz.turned(vertices, TURN_DEGREES), bare.faces, None))
            titles.append(title)
    picture = RESULTS / "unposing.png"
    viz.gallery(items, path=picture, titles=titles, columns=6, tile=(220, 300))
    written = record("unposing", {"torn_above": TORN, "characters": rows, "picture": picture.name})
    print("wrote", written, "and", picture)
    return 0


if __name__ == "__main__":
    sys.exit(main())
