"""Part accuracy and occupancy IoU of the shape module on characters it never saw.

Suites (design section 5; paper Table 2 and Table 4's "without inverse constraint"):

* ``stylized``: the generated stylized test pool (zero-shot: its seeds and three of its accessory
  kinds never occur in training), GT parts from the GT rig (a hat belongs to the head);
* ``stylized_first_stage``: the same characters with the shipped decoder's first stage, before its
  fine-tune with game-like copies (checkpoints/shape_paper_mlp_human.pt, the decoder the paper's MLP
  was trained with);
* ``stylized_without_inverse``: the same characters with the decoder trained without the inverse
  constraint (checkpoints/shape_human_no_inverse.pt), on the first stage's data and steps: compare it
  with ``stylized_first_stage``, which differs from it in the constraint alone;
* ``clothed``: the clothed test pool;
* ``real``: the humanoids of examples/realdata whose skin weights give GT parts (bone names mapped
  by ``zpt_lib.parts.OTHER_RIG_BONE_TO_PART``), less those the shipped decoder trained on;
* ``stylized_bodies_only`` (and ``..._without_inverse``): decoders whose labelled bodies kept human
  proportions (checkpoints/bodies_only, ``--proportion-copies 0``), the paper's protocol read strictly.

Each character is fitted with the fast schedule (decoder frozen, code only), then every vertex of
its own mesh gets a part. Writes benchmarks/results/parts.json. Target: stylized at least 86.9%.

    python benchmarks/shape_eval.py [--stylized 40] [--clothed 20]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def characters(n_stylized: int, n_clothed: int):
    """The test pools and the realdata humanoids, as ``zpt eval`` draws them: the real ones less
    those the shipped decoder was trained on (``zpt_lib.evaluate.real_suite``)."""
    from zpt_lib.evaluate import evaluation_characters, real_characters, real_suite
    from zpt_lib.pipeline import load_models

    real = real_characters(real_suite(load_models()))
    return {"stylized": evaluation_characters("stylized", n_stylized), "clothed": evaluation_characters("clothed", n_clothed),
            "real": [c for c in real if c.parts is not None]}  # rigs whose names give GT parts


def evaluate(model, init, chars, seed=0, head=None):
    """A row per character: part accuracy, IoU, fit seconds; with ``head`` (a part index), also
    the share of its GT head vertices (hats, antlers included) predicted as head."""
    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.shape import fit_character, occupancy_iou

    rows = []
    for c in chars:
        fit = fit_character(model, c, init=init, seed=seed, cache=False)
        held_out = sample_occupancy(c.vertices, c.faces, 20_000, np.random.default_rng(seed + 1))
        rows.append({"character": c.name, "vertices": c.n_vertices,
                     "part_accuracy_pct": 100 * float((fit.parts == c.parts).mean()),
                     "iou": occupancy_iou(model, fit.code, *held_out), "seconds": fit.seconds})
        if head is not None:
            rows[-1]["head_recall_pct"] = 100 * float((fit.parts[c.parts == head] == head).mean())
    return rows


def summarise(rows):
    return {"part_accuracy_pct": float(np.mean([r["part_accuracy_pct"] for r in rows])),
            "iou": float(np.mean([r["iou"] for r in rows])), "characters": len(rows), "per_character": rows}


#: Paired per-character differences of part accuracy the record reports (first minus second): the
#: game-like fine-tune, the inverse constraint (first stage with against without, nothing else
#: different) and the same in the paper-faithful bodies-only setting.
COMPARISONS = (("stylized", "stylized_first_stage"), ("stylized_first_stage", "stylized_without_inverse"),
               ("stylized_bodies_only", "stylized_bodies_only_without_inverse"))


def comparisons(suites: dict) -> dict:
    """{"A - B": paired difference with its 95% bootstrap interval} over the characters both hold."""
    from zpt_lib.metrics import paired_difference

    out = {}
    for a, b in COMPARISONS:
        if a not in suites or b not in suites:
            continue
        rows = [{r["character"]: r["part_accuracy_pct"] for r in suites[s]["per_character"]} for s in (a, b)]
        names = sorted(set(rows[0]) & set(rows[1]))
        diff = paired_difference([rows[0][n] for n in names], [rows[1][n] for n in names])
        out[f"{a} - {b}"] = {**diff, "higher_share": float(np.mean([rows[0][n] > rows[1][n] for n in names])),
                             "characters": len(names)}
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--stylized", type=int, default=40)
    parser.add_argument("--clothed", type=int, default=20)
    args = parser.parse_args()
    import torch

    from zpt_lib.shape import load_shape

    torch.set_num_threads(2)
    chars = characters(args.stylized, args.clothed)
    suites = {}
    # The shipped decoder, then its first stage (before the game-like fine-tune: the decoder that the
    # no-inverse one matches in everything but the constraint), then the ablations.
    runs = (("", "shape_human.pt"), ("_first_stage", "shape_paper_mlp_human.pt"),
            ("_without_inverse", "shape_human_no_inverse.pt"),
            ("_bodies_only", "bodies_only/shape_human.pt"),
            ("_bodies_only_without_inverse", "bodies_only/shape_human_no_inverse.pt"))
    for tag, ck in runs:
        if not (ROOT / "checkpoints" / ck).is_file():
            continue
        model, codes, info = load_shape(ROOT / "checkpoints" / ck)
        for suite, members in chars.items():
            if not members or (tag and suite != "stylized"):
                continue
            suites[suite + tag] = summarise(evaluate(model, codes, members))
            s = suites[suite + tag]
            print(f"{suite + tag:26s} part accuracy {s['part_accuracy_pct']:5.1f}%  IoU {s['iou']:.3f}  "
                  f"({s['characters']} characters, {ck})")
    metrics = {"part_accuracy_pct": {k: v["part_accuracy_pct"] for k, v in suites.items()},
               "iou": {k: v["iou"] for k, v in suites.items()}, "comparisons": comparisons(suites),
               "targets": {"stylized": ">= 86.9 (paper Table 2, Mixamo)"}, "suites": suites}
    from _record import record

    print_comparisons(metrics["comparisons"])
    print("written", record("parts", metrics))


def print_comparisons(found: dict) -> None:
    for name, d in found.items():
        print(f"{name:58s} {d['mean']:+6.2f} [{d['interval'][0]:+.2f}, {d['interval'][1]:+.2f}] "
              f"(higher on {round(d['higher_share'] * d['characters'])} of {d['characters']})")


if __name__ == "__main__":
    main()
