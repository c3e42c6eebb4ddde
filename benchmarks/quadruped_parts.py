"""Part accuracy and occupancy IoU of the quadruped shape module on animals it never saw.

Suites (the paper's Sec. 4.6 and Fig. 8 roles), with checkpoints/shape_quadruped.pt:

* ``stylized_hippo``: the stylized quadruped test pool (hippos, with antlers, a kind never seen in
  training), GT parts from the GT rig (antlers and hats belong to the head);
* ``hippo``: the plain hippo test bodies;
* ``real``: the realdata Husky, Wolf and Fox, GT parts from their skin weights through
  ``zpt_lib.parts.QUADRUPED_RIG_BONE_TO_PART`` (vendored in examples/realdata).

Each animal is fitted as any new character (decoder frozen, code only, the fast schedule), then
every vertex of its own mesh gets a part; ``head_recall_pct`` is the share of GT head vertices
(antlers, hats and ears included) predicted as head. Writes benchmarks/results/parts_quadruped.json.

    python benchmarks/quadruped_parts.py [--stylized 40] [--bodies 10] [--checkpoint C --name NAME]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--stylized", type=int, default=40)
    parser.add_argument("--bodies", type=int, default=10)
    parser.add_argument("--checkpoint", default=str(ROOT / "checkpoints" / "shape_quadruped.pt"),
                        help="the quadruped shape decoder to measure (default: the shipped one)")
    parser.add_argument("--name", default="parts_quadruped", help="the record: benchmarks/results/NAME.json")
    args = parser.parse_args()
    import torch
    from shape_eval import evaluate, summarise

    from data_gen import quadrupeds as Q
    from data_gen import stylized_quadrupeds as SQ
    from zpt_lib.evaluate import REAL_QUADRUPEDS, real_characters
    from zpt_lib.parts import QUADRUPED_PART_NAMES
    from zpt_lib.shape import load_shape

    torch.set_num_threads(2)
    model, codes, _ = load_shape(args.checkpoint)
    suites_chars = {
        "stylized_hippo": [SQ.make_stylized_quadruped(SQ.sample_quadruped_recipe(s, "test"))
                           for s in SQ.quadruped_recipe_seeds("test", args.stylized)],
        "hippo": [Q.make_quadruped(Q.sample_quadruped_params(s, "test"), name=f"hippo_{s}")
                  for s in Q.quadruped_pool_seeds("test", args.bodies)],
        "real": real_characters(REAL_QUADRUPEDS, "quadruped"),
    }
    head = QUADRUPED_PART_NAMES.index("head")
    suites = {}
    for suite, chars in suites_chars.items():
        if not chars:
            continue
        rows = evaluate(model, codes, chars, head=head)
        for row, c in zip(rows, chars):
            row["accessories"] = c.meta.get("accessories", [])
        suites[suite] = summarise(rows)
        suites[suite]["head_recall_pct"] = float(np.mean([r["head_recall_pct"] for r in rows]))
        s = suites[suite]
        print(f"{suite:16s} part accuracy {s['part_accuracy_pct']:5.1f}%  head recall {s['head_recall_pct']:5.1f}%  "
              f"IoU {s['iou']:.3f}  ({s['characters']} animals)")
    metrics = {"part_accuracy_pct": {k: v["part_accuracy_pct"] for k, v in suites.items()},
               "head_recall_pct": {k: v["head_recall_pct"] for k, v in suites.items()},
               "iou": {k: v["iou"] for k, v in suites.items()}, "suites": suites}
    from _record import record

    metrics["checkpoint"] = str(Path(args.checkpoint).resolve().relative_to(ROOT)) \
        if Path(args.checkpoint).resolve().is_relative_to(ROOT) else str(args.checkpoint)
    print("written", record(args.name, metrics))


if __name__ == "__main__":
    main()
