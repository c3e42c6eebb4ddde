"""Where test-time training moves the surface: edge lengths against the rest and against GT.

For validation characters (clothed humans by default) x validation clip frames, the shipped
models: the mean relative change of every edge's length, ``|l / l_ref - 1|``, of GT, of M alone
and of M tuned by TTT (``TTTConfig()``), measured against the rest lengths (what TTT's edge term
keeps) and against GT (what ELS scores), beside PMD; and M's own PMD on the driving body, skinned
about the joints M finds on it and about its rig's joints (what the driving term asks of the tuning). When TTT brings the edges nearer their rest
lengths but farther from GT, the GT itself stretches them (linear blend skinning near the joints)
and the tuning does what it is asked, not what the benchmark's GT does.

    python benchmarks/ttt_edges.py [--category clothed|human] [--characters 4] [--frames 3]

Result: ``benchmarks/results/ttt_edges_<category>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def edge_change(vertices, reference, faces) -> float:
    """Mean ``|l / l_ref - 1|`` over the edges of two (N, 3) copies of one mesh: 1 - ELS."""
    from zpt_lib.metrics import els

    return 1 - els(vertices, reference, faces)


def driving_body_error(models, codes) -> dict:
    """PMD of M on the driving body itself, every vertex, against its own rig's skinning, per pose,
    with the body skinned about the joints M finds on it and about its rig's joints."""
    import torch
    from dataclasses import replace

    from zpt_lib import ttt as T

    body = models.driving_body
    targets = T.driving_targets(models.prior, body, codes, np.arange(len(body.vertices))).numpy()
    about_rig = replace(body, joints=torch.as_tensor(np.asarray(body.rig_joints, np.float32))[None])
    error = lambda b: (100 * np.linalg.norm(T.deform_with(models.field, b, codes) - body.vertices - targets,
                                             axis=-1)).mean(1).tolist()
    return {"predicted_joints": error(body), "rig_joints": error(about_rig)}


def character_row(character, models, codes, rotations) -> dict:
    from zpt_lib import ttt as T
    from zpt_lib.evaluate import without_rig
    from zpt_lib.metrics import pmd
    from zpt_lib.pipeline import prepare
    from zpt_lib.skeleton import pose_character

    ready = prepare(without_rig(character), models)
    faces, rest = character.faces, character.vertices
    truth = pose_character(character, rotations)
    per_frame = []
    for i in range(len(codes)):
        alone = T.deform_with(models.field, ready.subject, codes[i:i + 1])[0]
        params = T.fine_tune(models.field, ready.subject, models.driving_body, codes[i:i + 1])[0]
        tuned = T.deform_with(models.field, ready.subject, codes[i:i + 1], params)[0]
        per_frame.append([edge_change(truth[i], rest, faces), edge_change(alone, rest, faces),
                          edge_change(tuned, rest, faces), edge_change(alone, truth[i], faces),
                          edge_change(tuned, truth[i], faces), pmd(alone[None], truth[i:i + 1]),
                          pmd(tuned[None], truth[i:i + 1])])
    keys = ["gt_vs_rest", "m_vs_rest", "ttt_vs_rest", "m_vs_gt", "ttt_vs_gt", "pmd_m", "pmd_ttt"]
    return {"character": character.name, "vertices": int(len(rest)), **dict(zip(keys, np.mean(per_frame, 0).tolist()))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--category", default="clothed", choices=["clothed", "human"])
    parser.add_argument("--characters", type=int, default=4)
    parser.add_argument("--frames", type=int, default=3)
    args = parser.parse_args(argv)
    from dataclasses import asdict

    from tqdm.auto import tqdm

    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.pipeline import load_models
    from zpt_lib.prior import encode
    from zpt_lib.ttt import TTTConfig

    models = load_models()
    characters, rotations = validation_pairs(args.characters, args.frames, args.category)
    codes = encode(models.prior, rotations)
    rows = [character_row(c, models, codes, rotations) for c in tqdm(characters, desc="characters")]
    driving = driving_body_error(models, codes)
    print("M's PMD on the driving body, per frame: about the joints M finds on it",
          " ".join(f"{e:.2f}" for e in driving["predicted_joints"]), "| about its rig's joints",
          " ".join(f"{e:.2f}" for e in driving["rig_joints"]))
    print(f"{'character':28s} {'vertices':>8s}   edge change vs rest: GT    M   M+TTT | vs GT: M   M+TTT | PMD M  M+TTT")
    for r in rows:
        print(f"{r['character']:28s} {r['vertices']:8d}   {r['gt_vs_rest']:.4f} {r['m_vs_rest']:.4f} {r['ttt_vs_rest']:.4f} | "
              f"{r['m_vs_gt']:.4f} {r['ttt_vs_gt']:.4f} | {r['pmd_m']:.2f} {r['pmd_ttt']:.2f}")
    print("wrote", record(f"ttt_edges_{args.category}", {
        "pool": f"{args.category} validation characters x validation clip frames", "characters": args.characters,
        "frames": args.frames, "ttt": asdict(TTTConfig()), "rows": rows,
        "driving_body_pmd": driving}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
