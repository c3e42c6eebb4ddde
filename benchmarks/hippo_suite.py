"""The ``hippo`` suite of ``zpt eval`` alone, for any folder of quadruped models (an experiment's).

Same pairs as the full evaluation (10 hippo bodies x 8 held-out clip frames, the salts the full run
gives them), every main method; writes benchmarks/results/NAME.json.

    python benchmarks/hippo_suite.py --checkpoints /tmp/qwide_ck --name hippo_jitter075
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--checkpoints", default=str(ROOT / "checkpoints"), help="folder of the quadruped models")
    parser.add_argument("--name", default="hippo_suite")
    args = parser.parse_args()
    import numpy as np

    from zpt_lib import evaluate as E
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    full = E.PROFILES["full"]
    ctx = E.Context.load(args.checkpoints, "quadruped")
    first_salt = full.stylized + full.clothed  # the hippos follow the human characters in the full run
    rows = []
    for i, hippo in enumerate(E.test_characters("hippo", full.hippo)):
        rotations = E.test_poses(full.poses, salt=first_salt + i, category="quadruped")
        codes = encode(ctx.models.prior, rotations)
        bare = E.without_rig(hippo)
        prepared = E.prepare_for(ctx, bare)
        scores = E.score(E.posed_by_methods(ctx, bare, codes, E.MAIN_METHODS, prepared),
                         pose_character(hippo, rotations), hippo.faces)
        rows.append({"character": hippo.name, "pairs": len(codes), "parts": float(np.mean(prepared["ours"].parts == hippo.parts)),
                     **scores})
        print(hippo.name, {m: f"{v['pmd']:.2f}/{v['els']:.3f}" for m, v in scores.items()})
    table = {m: {k: float(np.mean([r[m][k] for r in rows])) for k in ("pmd", "els")} for m in E.MAIN_METHODS}
    for m, v in table.items():
        print(f"{m:18s} PMD {v['pmd']:6.2f}  ELS {v['els']:.3f}")
    from _record import record

    print("written", record(args.name, {"checkpoints": args.checkpoints, "hippo": table, "per_character": rows,
                                         "parts_pct": 100 * float(np.mean([r["parts"] for r in rows]))}))


if __name__ == "__main__":
    main()
