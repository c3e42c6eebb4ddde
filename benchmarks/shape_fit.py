"""Fitting a new character's shape code: our schedule against the paper's, in the same run.

For unseen stylized test characters and the shipped decoder (checkpoints/shape_human.pt): time the
whole fit of one character (occupancy samples included) with ``zpt_lib.shape.FitSchedule()`` and
with the paper's schedule (2,000 Adam steps of 2,000 points), and the occupancy IoU each reaches
on 20,000 held-out points. Target: at most 3.4 s, at least 99% of the 2,000-step IoU.

    python benchmarks/shape_fit.py [--characters 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--characters", type=int, default=5)
    parser.add_argument("--checkpoint", default="checkpoints/shape_human.pt")
    args = parser.parse_args()
    import torch

    from data_gen.stylized import make_stylized, pool_seeds, sample_recipe
    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.shape import PAPER_SCHEDULE, FitSchedule, fit_code, load_shape, occupancy_iou

    torch.set_num_threads(2)
    model, codes, _ = load_shape(Path(__file__).resolve().parent.parent / args.checkpoint)
    init = codes  # start from the best training code
    ours = FitSchedule()
    rows = []
    for seed in pool_seeds("test", args.characters):
        c = make_stylized(sample_recipe(seed, "test"))
        held_out = sample_occupancy(c.vertices, c.faces, 20_000, np.random.default_rng(seed + 1))
        result = {"character": c.name, "vertices": c.n_vertices}
        for name, schedule in (("ours", ours), ("paper_2000_steps", PAPER_SCHEDULE)):
            start = time.perf_counter()
            points, inside = sample_occupancy(c.vertices, c.faces, schedule.n_points, np.random.default_rng(seed))
            code, _ = fit_code(model, points, inside, schedule, init=init)
            seconds = time.perf_counter() - start
            result[f"seconds_{name}"] = seconds
            result[f"iou_{name}"] = occupancy_iou(model, code, *held_out)
        rows.append(result)
        print(f"{c.name:24s} ours {result['seconds_ours']:5.2f} s IoU {result['iou_ours']:.4f} | "
              f"2000 steps {result['seconds_paper_2000_steps']:6.2f} s IoU {result['iou_paper_2000_steps']:.4f}")
    mean = lambda k: float(np.mean([r[k] for r in rows]))  # noqa: E731
    metrics = {"seconds": mean("seconds_ours"), "iou": mean("iou_ours"),
               "seconds_2000_steps": mean("seconds_paper_2000_steps"), "iou_2000_steps": mean("iou_paper_2000_steps"),
               "iou_share_of_2000_steps": mean("iou_ours") / mean("iou_paper_2000_steps"),
               "schedule": ours.__dict__, "paper_schedule": PAPER_SCHEDULE.__dict__,
               "targets": {"seconds": "<= 3.4", "iou_share_of_2000_steps": ">= 0.99"}, "per_character": rows}
    print(f"mean: ours {metrics['seconds']:.2f} s, IoU {metrics['iou']:.4f} "
          f"({100 * metrics['iou_share_of_2000_steps']:.1f}% of the 2000-step IoU {metrics['iou_2000_steps']:.4f}, "
          f"{metrics['seconds_2000_steps']:.1f} s)")
    from _record import record

    print("written", record("shape_fit", metrics))


if __name__ == "__main__":
    main()
