"""How much of each vertex's skin weight the exported rig's 4-influence cut drops, with M's weights and with bone heat's mixed in.

The exported rig (``zpt_lib.rig_export``) keeps each vertex's 4 largest weights, as glTF's one
``JOINTS_0`` / ``WEIGHTS_0`` pair and most engines want. Session 30's gate found the rig's real ELS
measurably lower with bone heat's tuned quarter share (``eval_compare_session30_rig_export.json``,
-0.008 [-0.015, -0.003]) while ours' was not. A guess: mixing two sources of weights whose largest
joints differ spreads a vertex over more joints, so the cut drops more of its weight. This counts it
on the two real validation characters (``zpt_lib.train.REAL_SHAPE_TRAINING``; the test pools and the
real suite are not read), the weights tuned by TTT on the rig's exercise poses, as ``zpt rig`` does:
the mean mass dropped per vertex, its 95th percentile, the share of vertices losing more than 0.1,
and how many joints hold more than 0.01 of a vertex. No posing, no PMD: a diagnosis, not a choice.

    python benchmarks/rig_influences.py    # -> benchmarks/results/rig_influences.json

Session 30 (2-core AMD EPYC, 1 minute): the guess holds on both. With bone heat's tuned quarter share the cut drops
more: the adventurer 0.4% -> 1.3% of a vertex's weight on average (more than 0.1 on 0.6% -> 4.0% of the vertices),
the witch 3.2% -> 5.9% (11.2% -> 20.0%); the joints holding more than 0.01 of a vertex 2.35 -> 3.34 and 2.80 -> 4.45.
Not yet shown: that this is what costs the rig's ELS (a rig with 8 influences, glTF's ``JOINTS_1``, would tell).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def dropped_by_the_cut(weights, k: int) -> dict:
    """What keeping the ``k`` largest of each row of ``weights`` (N, J) drops."""
    largest = np.sort(np.asarray(weights, np.float64), axis=1)[:, ::-1]
    dropped = 1.0 - largest[:, :k].sum(1)
    return {"mean": float(dropped.mean()), "p95": float(np.percentile(dropped, 95)),
            "share_over_0.1": float((dropped > 0.1).mean()), "joints_over_0.01": float((largest > 0.01).sum(1).mean())}


def main() -> int:
    from zpt_lib.config import REALDATA
    from zpt_lib.evaluate import without_rig
    from zpt_lib.io import load_character
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.rig_export import MAX_INFLUENCES, exercise_poses, skinning_weights
    from zpt_lib.train import REAL_SHAPE_TRAINING
    from zpt_lib.ttt import TTTConfig

    models = load_models()
    codes = exercise_poses(models.prior)
    rows = []
    for name in REAL_SHAPE_TRAINING:
        character = load_character(REALDATA / name)
        for weights in ("field", "heat"):
            ready = prepare(without_rig(character), models, weights=weights)
            tuned = skinning_weights(models.field, ready.subject, models.driving_body, codes,
                                     TTTConfig.for_category("human"))
            row = {"character": character.name, "weights": weights, **dropped_by_the_cut(tuned, MAX_INFLUENCES)}
            rows.append(row)
            print(f"{character.name:18s} {weights:5s} dropped: mean {row['mean']:.3f}, p95 {row['p95']:.3f}, "
                  f"> 0.1 on {100 * row['share_over_0.1']:.1f}%; joints > 0.01: {row['joints_over_0.01']:.2f}")
    print("wrote", record("rig_influences", {"influences": MAX_INFLUENCES, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
