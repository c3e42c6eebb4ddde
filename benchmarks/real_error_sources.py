"""Where the error on real characters comes from: the pose code, the rest pose, or the field.

The `real` suite of ``zpt eval --profile full`` (every rigged humanoid of the developer set with
clips, every clip, 4 frames inside each; GT the file's own skinning), and per pair, in this one
run, beside ours (the rest estimated and undone: ``zpt_lib.rest``), ours with the rest read as a
T-pose (``ours_t_pose_rest``, as before the estimate and as the paper does), ours without TTT,
skinning transfer and doing nothing:

* **the pose code's own error**: the angle (degrees) between the decoded code's bones and the
  retargeted clip frame's they were fitted to, averaged over the bones and frames
  (``evaluate.pose_code_error_degrees``; the codes are read as ``zpt transfer`` reads a rig);
* ``gt_rig_by_code``: the character's *own* rig (its joints and skin weights, what no method is
  given) posed by the decoded pose, its rest taken as our T-pose, as the pose field takes it;
* ``gt_rig_by_code_rest_known``: the same rig, each limb turned from where the rig rests instead
  (the spine, collars, neck, hands and feet are already read as turns from the rig's own rest);
* ``ours_rest_known``: ours, given the pose relative to the rig's rest (the rest read off the GT
  rig: an upper bound for a method that estimates the rest pose and undoes it);
* ``ours_rig_joints`` (since session 27): the same with the rig's own joints in place of the fitted
  ones (``evaluate.with_rig_joints``), so the gap from ``ours_rest_known`` is what the joints cost
  and the gap to ``gt_rig_by_code_rest_known`` what M's weights (and residual) cost.

So ``gt_rig_by_code_rest_known`` is the best any method given this code could do (pose code and
rest as they are), the gap to ``gt_rig_by_code`` what an A-pose rest costs a T-pose method, and the
gap from ours to them what the field's own joints and weights cost. Intervals: 95% bootstrap over
characters; paired differences per character.

    python benchmarks/real_error_sources.py                            # -> results/real_error_sources.json
    python benchmarks/real_error_sources.py --suites real-quadruped    # -> results/real_error_sources_quadruped.json
    python benchmarks/real_error_sources.py --frames 1 --methods do_nothing ours ours_t_pose_rest skinning_transfer \
        --record real_rest_estimate    # the rest estimate on the real suite, one frame a clip (a quicker run)
    python benchmarks/real_error_sources.py --methods do_nothing ours_rest_known ours_rig_joints \
        gt_rig_by_code_rest_known --record real_error_sources_joints    # what the joints cost (session 27)

Each clip's row is written to ``results/RECORD-SUITES_rows.jsonl`` as the clip ends; ``--resume`` goes on
from a run that stopped (the same code, models and settings only: ``zpt_lib.evaluate.RowLog``).

The animals' codes are read the same way, and no animal's rest is a pose convention (its legs' slant
is anatomy: ``retarget.QUADRUPED_SKELETON``), so ``gt_rig_by_code`` already poses the animal from its
rest (no rest-known variant there).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import RESULTS, record  # noqa: E402

#: Per suite, the methods and references run (the animals' codes are already relative to the source's
#: rest, so there is no rest to undo: ``evaluate.SUITE_METHODS``).
METHODS = {"real": ("do_nothing", "ours", "ours_t_pose_rest", "ours_no_ttt", "skinning_transfer", "gt_rig_by_code",
                    "gt_rig_by_code_rest_known", "ours_rest_known", "ours_rig_joints"),
           "real-quadruped": ("do_nothing", "ours", "ours_no_ttt", "skinning_transfer", "gt_rig_by_code")}
#: The differences the report is about: (a, b) is a - b per character.
GAPS = {"real": (("ours", "do_nothing"), ("ours", "ours_t_pose_rest"), ("ours", "skinning_transfer"),
                 ("ours", "gt_rig_by_code_rest_known"), ("gt_rig_by_code", "gt_rig_by_code_rest_known"),
                 ("ours_rest_known", "ours"), ("ours_rest_known", "ours_t_pose_rest"),
                 ("ours_rig_joints", "ours_rest_known"), ("ours_rig_joints", "gt_rig_by_code_rest_known"),
                 ("gt_rig_by_code_rest_known", "do_nothing")),
        "real-quadruped": (("ours", "do_nothing"), ("ours", "gt_rig_by_code"), ("gt_rig_by_code", "do_nothing"))}


def summary(rows: list, suite: str = "real") -> dict:
    """Per method the pair-weighted PMD / ELS with intervals over characters, the code error, the gaps."""
    from zpt_lib.evaluate import paired, pairs_per_character, per_character, pose_code_error_summary
    from zpt_lib.metrics import bootstrap_interval

    weights = pairs_per_character(rows)
    out = {"methods": {}, "gaps": {}}
    for method in METHODS[suite]:
        out["methods"][method] = {}
        for key in ("pmd", "els"):
            means = per_character(rows, method, key)
            w = [weights[n] for n in means]
            out["methods"][method][key] = float(np.average(list(means.values()), weights=w))
            out["methods"][method][f"{key}_interval"] = list(bootstrap_interval(list(means.values()), weights=w))
    out["pose_code_error_degrees"] = pose_code_error_summary(rows)
    for a, b in GAPS[suite]:
        out["gaps"][f"{a} - {b}"] = paired(rows, a, b, "pmd")
    out["per_character"] = {name: {m: per_character(rows, m, "pmd")[name] for m in METHODS[suite]} for name in weights}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="full", choices=["quick", "full"])
    parser.add_argument("--suites", nargs="+", default=["real"], choices=["real", "real-quadruped"],
                        help="the real suites to run (default: the humanoids)")
    parser.add_argument("--frames", type=int, default=None, help="frames per clip (default: the profile's)")
    parser.add_argument("--methods", nargs="+", default=None,
                        help="only these methods and references (default: all of the suite's); gaps need both sides")
    parser.add_argument("--record", default=None, help="the record's name (default: real_error_sources[_quadruped])")
    parser.add_argument("--resume", action="store_true",
                        help="go on from the clips benchmarks/results/RECORD-SUITES_rows.jsonl holds (each clip's row is "
                             "written there as it ends), when the same code, models and settings wrote them")
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E

    prof = E.PROFILES[args.profile]
    frames = args.frames or prof.real_frames
    if args.methods:
        for suite in args.suites:
            METHODS[suite] = tuple(m for m in METHODS[suite] if m in args.methods)
            GAPS[suite] = tuple((a, b) for a, b in GAPS[suite] if {a, b} <= set(METHODS[suite]))
    ctx = E.Context.load()
    cases = [case for case in E._real_cases(prof, ctx, E.quadruped_context()) if case[0] in args.suites]
    rows = {suite: [] for suite in args.suites}
    settings = f"{args.profile} frames={frames} " + " ".join(f"{s}:{','.join(METHODS[s])}" for s in args.suites)
    log_name = f"{args.record or 'real_error_sources'}-{'-'.join(args.suites)}_rows.jsonl"
    log = E.RowLog(RESULTS / log_name, settings, resume=args.resume)
    with tqdm(total=sum(len(clips) for *_, clips, _ in cases), desc="real clips", unit="clip") as bar:
        for suite, character, c, clips, source in cases:
            prepared = {}  # once per character, and only when a clip of it is not in the log
            for clip in clips:
                def row():
                    if not prepared:
                        prepared.update(E.prepare_for(c, E.without_rig(character)))
                    return {suite: [E.real_clip_row(suite, character, c, clip, source, frames, prepared,
                                                    METHODS[suite])]}
                rows[suite].extend(log.case(f"{suite}/{character.name}/{clip}", row)[suite])
                bar.update()
    results = {suite: {**summary(rows[suite], suite), "pairs": int(sum(r["pairs"] for r in rows[suite])),
                       "frames_per_clip": frames,
                       "rows": rows[suite]} for suite in args.suites}
    for suite, result in results.items():
        print(f"\n{suite} ({result['pairs']} pairs)\n{'method':28s} {'PMD':>6s} {'95% interval':>16s} {'ELS':>6s}")
        for method, m in result["methods"].items():
            print(f"{method:28s} {m['pmd']:6.2f} [{m['pmd_interval'][0]:6.2f}, {m['pmd_interval'][1]:6.2f}] {m['els']:6.3f}")
        code = result["pose_code_error_degrees"]
        print(f"pose code's own error: {code['mean']:.1f} degrees [{code['interval'][0]:.1f}, {code['interval'][1]:.1f}]")
        for name, d in result["gaps"].items():
            print(f"{name:50s} {d['mean']:+6.2f} [{d['interval'][0]:+.2f}, {d['interval'][1]:+.2f}], "
                  f"lower on {100 * d['lower_share']:.0f}% of {d['characters']}")
        name = args.record or "real_error_sources" + ("" if suite == "real" else "_quadruped")
        print("wrote", record(name, {"profile": args.profile, "suite": suite, **result}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
