"""Rest poses as they come, the training route (#18 item 2): a pose field trained on drawn rests
against the shipped one, which estimates the rest and undoes it; on the validation pool.

The candidate is a folder with ``pose_human.pt`` and ``driving_body_human.npz`` from ``zpt train
pose --rest-copies 1`` (every training body also at a rest drawn from ``data_gen.rests.REST_RANGES``,
the target pose absolute), and ``shape_human.pt`` when it has a shape decoder of its own (``zpt train
shape --rest-copies 1``; else the shipped one). Characters: the A- and T-posed copies of
``rest_estimate.py`` (12 stylized validation characters, each at a drawn rest and at its T-pose,
normalised as a loaded file is), posed to frames of validation clips; GT is each character's own
rig posed from its T-pose. Methods, all with test-time training (the category's defaults):

* ``shipped_estimate``: the shipped field, the rest estimated and undone (today's default);
* ``shipped_t_pose``: the shipped field, the rest read as a T-pose (the paper's way);
* ``candidate``: the candidate field, the mesh as it rests (``prepare(rest="t-pose")``: no
  estimate, the field reads the rest off the mesh);
* ``candidate_estimate``: the candidate field with the rest estimated and undone;
* ``routed`` (session 38): the estimate chooses the models: the shipped ones where it reads the
  character as resting in our T-pose (no limb turned, or no human body fits it), the candidate's
  with the rest undone where it turns a limb;
* ``do_nothing``.

The rule, fixed before the run: a candidate method replaces ``shipped_estimate`` when on the
A-posed copies its paired PMD difference against it has its interval below zero, on the T-posed
copies the interval's upper end is within +1% of ``shipped_estimate``'s PMD, and on both the ELS
difference's lower end is above -0.002; of the two candidate methods, the lower A-posed PMD among
those that pass.

    python benchmarks/rest_training.py --candidate checkpoints/experiments/rest_copies [--characters 12] [--frames 4]
        [--skip 0] [--record rest_training]

``routed`` was thought of after reading ``rest_training_narrow_rests_t_field.json``'s rows (the first
12 validation characters: routed there, the A-posed copies -2.57 [-4.38, -0.77], the T-posed ones
+0.00, none of their estimates turning a limb), so it is judged by the same rule, fixed before its
run, on characters those rows did not hold: ``--skip 12 --characters 24`` (validation characters
12-35).

Results: ``benchmarks/results/rest_training.json`` (the field trained from scratch on drawn rests, 7,000 steps) and
``rest_training_finetuned.json`` (the shipped field trained 1,500 steps more on them, ``zpt train pose --start-from``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

T_POSE_MARGIN = 0.01  # share of shipped_estimate's PMD a method may cost on T-posed copies
ELS_MARGIN = -0.002  # lowest ELS difference (lower end of the interval) allowed
REFERENCE = "shipped_estimate"
CANDIDATES = ("candidate", "candidate_estimate", "routed")


def score(models, bare, codes, truth, rest: str) -> tuple:
    """(mean PMD, mean ELS, whether the rest was read as other than our T-pose) of ``bare`` posed by
    ``codes`` (absolute) through the pipeline."""
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import prepare, transfer

    ready = prepare(bare, models, rest=rest)
    posed = transfer(ready, codes, models=models, frame="normalised")
    turned = ready.rest is not None and bool(ready.rest.turned(models.prior))
    return float(pmd(posed, truth)), float(els(posed, truth, bare.faces)), turned


def summarise(rows, methods) -> dict:
    from zpt_lib.metrics import bootstrap_interval, paired_difference

    out = {}
    for kind in ("A", "T"):
        per = [r for r in rows if r["rest"] == kind]

        def column(m, i):
            return [r["scores"][m][i] for r in per]

        out[kind] = {m: {"pmd": float(np.mean(column(m, 0))), "pmd_interval": bootstrap_interval(column(m, 0)),
                         "els": float(np.mean(column(m, 1))),
                         "pmd_vs_reference": paired_difference(column(m, 0), column(REFERENCE, 0)),
                         "els_vs_reference": paired_difference(column(m, 1), column(REFERENCE, 1))}
                     for m in methods}
    return out


def passes(summary, method) -> bool:
    a, t = summary["A"][method], summary["T"][method]
    return (a["pmd_vs_reference"]["interval"][1] < 0
            and t["pmd_vs_reference"]["interval"][1] <= T_POSE_MARGIN * summary["T"][REFERENCE]["pmd"]
            and min(a["els_vs_reference"]["interval"][0], t["els_vs_reference"]["interval"][0]) > ELS_MARGIN)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--candidate", required=True, help="folder with pose_human.pt and driving_body_human.npz")
    parser.add_argument("--characters", type=int, default=12)
    parser.add_argument("--skip", type=int, default=0, help="leave out the first SKIP validation characters")
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--record", default="rest_training", help="record name under benchmarks/results/")
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    from benchmarks.rest_estimate import drawn_rests, rested_copy
    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS, load_models
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    shipped = load_models()
    own_shape = Path(args.candidate) / "shape_human.pt"  # a candidate trained with its own shape decoder
    candidate = load_models(args.candidate, shape=own_shape if own_shape.is_file() else
                            Path(DEFAULT_CHECKPOINTS) / "shape_human.pt")
    characters, rotations = validation_pairs(args.skip + args.characters, args.frames)
    characters = characters[args.skip:]
    codes = encode(shipped.prior, rotations)
    methods = {"shipped_estimate": (shipped, "estimate"), "shipped_t_pose": (shipped, "t-pose"),
               "candidate": (candidate, "t-pose"), "candidate_estimate": (candidate, "estimate")}
    rows = []
    for character, kind, angles in tqdm(drawn_rests(characters), total=2 * len(characters), desc="rested copies"):
        bare, transform = rested_copy(character, angles, f"{character.name}_{kind}")
        truth = transform.to_normalised(pose_character(character, rotations).reshape(-1, 3)).reshape(
            len(rotations), -1, 3)
        still = np.broadcast_to(bare.vertices, truth.shape)
        scores = {"do_nothing": (float(pmd(still, truth)), float(els(still, truth, bare.faces)))}
        scores.update({m: score(models, bare, codes, truth, rest) for m, (models, rest) in methods.items()})
        scores["routed"] = scores["candidate_estimate" if scores["shipped_estimate"][2] else "shipped_estimate"]
        rows.append({"character": character.name, "rest": kind, "angles": angles, "scores": scores})
    summary = summarise(rows, ["do_nothing", *methods, "routed"])
    passing = [m for m in CANDIDATES if passes(summary, m)]
    chosen = min(passing, key=lambda m: summary["A"][m]["pmd"]) if passing else None
    written = record(args.record, {
        "candidate": str(args.candidate),
        "pool": "stylized validation characters, each at a drawn rest (A) and at its T-pose (T), x validation clip frames",
        "characters": args.characters, "skipped": args.skip, "frames": args.frames,
        "rule": f"a candidate method replaces {REFERENCE} when its A-posed paired PMD interval is below zero, its "
                f"T-posed upper end within +{T_POSE_MARGIN:.0%} of {REFERENCE}'s PMD, and its ELS lower ends above "
                f"{ELS_MARGIN} on both; the lower A-posed PMD of those that pass",
        "summary": summary, "passing": passing, "chosen": chosen, "per_character": rows})
    for kind in ("A", "T"):
        print(f"rest {kind}: {'method':20s} {'PMD':>6s} {'ELS':>7s}   vs {REFERENCE}: PMD [interval]   ELS [interval]")
        for m, s in summary[kind].items():
            (pl, ph), (el, eh) = s["pmd_vs_reference"]["interval"], s["els_vs_reference"]["interval"]
            print(f"        {m:20s} {s['pmd']:6.3f} {s['els']:7.4f}   {s['pmd_vs_reference']['mean']:+.3f} "
                  f"[{pl:+.3f}, {ph:+.3f}]   {s['els_vs_reference']['mean']:+.4f} [{el:+.4f}, {eh:+.4f}]")
    print(f"passing: {passing}; chosen: {chosen}")
    print("written", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
