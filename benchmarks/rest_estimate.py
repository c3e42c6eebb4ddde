"""Rest poses as they come (#18 item 2), chosen on the validation pool: estimate and undo the rest.

Stylized *validation* characters (``data_gen.stylized.pool_seeds("validation")``), each posed by
its own rig into a rest drawn from the range real characters rest in (upper arms 0-60 degrees
below horizontal, elbows bent up to 15, thighs out up to 10, knees bent up to 10) and then
normalised as a loaded file is: that mesh is the character given to the method, bare. Every
character is also given as it was made (its T-pose), where undoing an estimated rest can only
cost. The target poses are frames of validation clips (``benchmarks/ttt_sweep.validation_pairs``),
absolute as a clip gives them; GT is the character's own rig posed by them from its T-pose.

Methods, all with test-time training (``TTTConfig()``): ``ours`` as before (the rest read as a
T-pose); ``ours_rest_estimated`` (the rest estimated by ``zpt_lib.rest.estimate_rest`` and undone
by ``codes_relative_to_rest``, limbs within ``T_POSE_DEGREES`` of a T-pose left alone);
``ours_rest_estimated_arms`` (the same, only the upper arms turned: the elbows, hips and knees
read as straight: ``zpt_lib.rest.arms_only``); ``ours_rest_known`` (the rest the character was posed into, undone: the best
an estimate can do); ``do_nothing``. Per character: mean PMD and ELS over the frames; per
method: the mean with its bootstrap interval and the paired difference against ``ours``, for the
A-posed and the T-posed copies apart. The arm angle the estimate reads is reported against the
truth.

The rule, fixed before the run: the variant kept is the one with the lowest mean PMD on the
A-posed copies among those whose paired difference against ``ours`` on the T-posed copies stays
below +1% of ours' PMD (upper end of the interval); the estimate becomes the default only when its
interval on the A-posed copies is below zero.

    python benchmarks/rest_estimate.py [--characters 12] [--frames 4]

Result: ``benchmarks/results/rest_estimate.json``. Round 1 (``rest_estimate_round1.json``: one
threshold of 0, 15 or 25 degrees, every limb, no plausibility check, the rest-relative codes
re-encoded) chose nothing: on the T-posed copies every threshold cost PMD (+0.54 to +0.98), on
two characters the fit had raised the arms or folded the forearms up into a pair of wings. Round
2 checks each limb (``zpt_lib.rest.plausible``), fits the rest-relative codes from the codes
themselves and tries the arms alone. Round 2 chose the arms alone (``zpt_lib.rest.REST_LIMBS``):
-1.83 [-3.32, -0.69] on the A-posed copies (the rest known: -2.29), no change on the T-posed ones.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

from data_gen.rests import REST_RANGES as RANGES  # noqa: E402
T_POSE_MARGIN = 0.01  # share of ours' PMD a threshold may cost on T-posed characters


def drawn_rests(characters):
    """(character, kind, angles) for each character at a rest drawn from :data:`RANGES` ("A") and at
    its T-pose ("T"): one seeded sequence of draws, so every rest benchmark reads the same copies."""
    from data_gen.rests import draw_rest

    rng = np.random.default_rng(2026)
    for character in characters:
        drawn = draw_rest(rng)
        for kind, angles in (("A", drawn), ("T", dict.fromkeys(RANGES, 0.0))):
            yield character, kind, angles


def rested_copy(character, angles: dict, name: str):
    """The character posed by its rig into the rest ``angles``, normalised as a file is, bare;
    and the similarity that normalised it (applied to the GT too)."""
    from data_gen.rests import rested_body
    from zpt_lib.character import Character

    rested = rested_body(character, angles, name)
    return Character(rested.body.vertices, character.faces, name=name), rested.transform


def score_methods(models, prepared, codes, truth, faces, variants: dict) -> dict:
    """{method: (mean PMD, mean ELS)} over the frames; ``variants``: {method: codes for ours}."""
    from zpt_lib.metrics import els, pmd
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    out = {"do_nothing": (pmd(np.broadcast_to(prepared.subject.vertices, truth.shape), truth),
                          els(np.broadcast_to(prepared.subject.vertices, truth.shape), truth, faces))}
    for method, method_codes in {"ours": codes, **variants}.items():
        params, _ = fine_tune(models.field, prepared.subject, models.driving_body, method_codes, TTTConfig())
        posed = deform_with(models.field, prepared.subject, method_codes, params)
        out[method] = (pmd(posed, truth), els(posed, truth, faces))
    return {k: (float(p), float(e)) for k, (p, e) in out.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12)
    parser.add_argument("--frames", type=int, default=4)
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.metrics import bootstrap_interval, paired_difference
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.prior import encode
    from zpt_lib.rest import (T_POSE_DEGREES, arms_only, codes_relative_to_rest, estimate_rest, limb_bones,
                              rest_rotations)
    from zpt_lib.retarget import bone_directions
    from zpt_lib.skeleton import pose_character

    models = load_models()
    prior, names = models.prior, models.prior.config.joint_names
    bones = limb_bones(prior)
    characters, rotations = validation_pairs(args.characters, args.frames)
    codes = encode(prior, rotations)
    rows = []
    for character, kind, angles in tqdm(drawn_rests(characters), total=2 * len(characters), desc="rested copies"):
        rest = rest_rotations(names, **angles)
        bare, transform = rested_copy(character, angles, f"{character.name}_{kind}")
        truth = transform.to_normalised(pose_character(character, rotations).reshape(-1, 3)).reshape(
            len(rotations), -1, 3)
        ready = prepare(bare, models, rest="t-pose")  # "ours": the rest read as a T-pose
        start = time.perf_counter()
        estimate = estimate_rest(bare.vertices, bare.faces, models.driving_body, prior, limbs="all")
        seconds = time.perf_counter() - start
        known = bone_directions(prior, rest[None], bones)[0].double().numpy()
        variants = {"ours_rest_estimated": codes_relative_to_rest(prior, codes, bones, estimate.directions,
                                                                  T_POSE_DEGREES),
                    "ours_rest_estimated_arms": codes_relative_to_rest(
                        prior, codes, bones, arms_only(prior, bones, estimate.directions), T_POSE_DEGREES)}
        variants["ours_rest_known"] = codes_relative_to_rest(prior, codes, bones, known)
        scores = score_methods(models, ready, codes, truth, bare.faces, variants)
        rows.append({"character": character.name, "rest": kind, "angles": angles,
                     "estimated_arms": estimate.upper_arm_degrees(), "estimate_seconds": seconds,
                     "chamfer": estimate.chamfer, "scores": scores})
    methods = list(rows[0]["scores"])
    summary = {}
    for kind in ("A", "T"):
        per = [r for r in rows if r["rest"] == kind]
        ours = [r["scores"]["ours"][0] for r in per]
        summary[kind] = {m: {"pmd": float(np.mean([r["scores"][m][0] for r in per])),
                             "pmd_interval": bootstrap_interval([r["scores"][m][0] for r in per]),
                             "els": float(np.mean([r["scores"][m][1] for r in per])),
                             "pmd_vs_ours": paired_difference([r["scores"][m][0] for r in per], ours),
                             "els_vs_ours": paired_difference([r["scores"][m][1] for r in per],
                                                              [r["scores"]["ours"][1] for r in per])}
                         for m in methods}
    arm_errors = [abs(r["estimated_arms"][s] - r["angles"]["arms"]) for r in rows for s in ("Left", "Right")]
    candidates = [m for m in methods if m.startswith("ours_rest_estimated")
                  and summary["T"][m]["pmd_vs_ours"]["interval"][1] <= T_POSE_MARGIN * summary["T"]["ours"]["pmd"]]
    chosen = min(candidates, key=lambda m: summary["A"][m]["pmd"]) if candidates else None
    default = bool(chosen and summary["A"][chosen]["pmd_vs_ours"]["interval"][1] < 0)
    written = record("rest_estimate", {
        "pool": "stylized validation characters, each at a drawn rest (A) and at its T-pose (T), x validation clip frames",
        "characters": args.characters, "frames": args.frames, "ranges_degrees": RANGES, "t_pose_degrees": T_POSE_DEGREES,
        "rule": f"lowest A-posed PMD among the estimated variants within +{T_POSE_MARGIN:.0%} of ours on T-posed copies; "
                "default when its A-posed paired interval against ours is below zero",
        "arm_angle_error_degrees": {"mean": float(np.mean(arm_errors)), "interval": bootstrap_interval(arm_errors)},
        "estimate_seconds": float(np.mean([r["estimate_seconds"] for r in rows])),
        "summary": summary, "chosen": chosen, "estimate_by_default": default, "per_character": rows})
    for kind in ("A", "T"):
        print(f"rest {kind}: {'method':28s} {'PMD':>6s} {'ELS':>7s}   vs ours: PMD [interval]")
        for m, s in summary[kind].items():
            low, high = s["pmd_vs_ours"]["interval"]
            print(f"        {m:28s} {s['pmd']:6.3f} {s['els']:7.4f}   {s['pmd_vs_ours']['mean']:+.3f} [{low:+.3f}, {high:+.3f}]")
    print(f"arm angle error {np.mean(arm_errors):.1f} degrees; chosen {chosen}; by default: {default}")
    print("written", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
