"""How cheap can the rest estimate be (#20: a new character's first prepare), chosen on the validation pool.

``zpt_lib.rest.estimate_rest`` runs once per new human character and was the slowest stage of a
cold start (about 11-14 s on 2 cores: 200 Adam steps, 2,000 surface samples each side, three
starts; most of it the k-d tree queries of the chamfer distance). Here each setting of steps and
samples reads the rest of the same characters as ``benchmarks/rest_estimate.py`` (the stylized
*validation* characters, each at the same drawn rest "A" and at its own T-pose "T"), and is scored
on what the pose transfer uses of it: the upper arms' angle below horizontal (the truth: the drawn
angle, 0 at the T-pose) and which limbs it turns poses from (``RestEstimate.turned``).

The rule, fixed before the run: the setting kept is the fastest one that (1) turns no limb on a
T-posed copy that the current setting leaves alone, and (2) reads the arms of the A-posed copies
no worse than the current setting: the upper end of the paired difference of the absolute arm
angle error is at most +1 degree.

    python benchmarks/rest_estimate_speed.py [--characters 12] [--round steps|race|sweep]

Result: ``benchmarks/results/rest_estimate_speed.json`` (Intel Xeon, 2 cores): 100 steps and 2,000
samples (``zpt_lib.rest.REST_STEPS``), 4.9 s a fit against 10.1 s, the A-posed arm error 3.8
degrees against 6.7 (-2.87 [-8.65, +0.11]: one A-posed character the longer fit read as a T-pose),
no T-posed copy turned. Fewer samples cost 0.5-0.6 degrees (intervals above zero); 50 steps of
1,000 samples (1.9 s) missed the margin (upper end +1.02).

Round "race" (``rest_estimate_speed_race.json``, AMD EPYC, 2 cores), against the 100-step fit with
its three starts run to the end (2.2 s a fit): letting only the closest start go on after 40, 20 or
10 steps took 1.6-1.7 s (the three within timing noise of each other), read the A-posed arms as well
(paired -0.06 to -0.13 degrees, intervals from -0.34 to +0.04) and turned no T-posed copy; after 5
steps (1.4 s) one T-posed copy was turned. The rule picks 10; it is not on by default
(``zpt_lib.rest.REST_RACE``): this pool's rests do not span the real characters' (arms to 80
degrees down), on which it reads some rests differently (``benchmarks/rest_readings_real.py``).

Rounds "sweep" and "trim" (``--characters 40``: the 12 characters of the other rounds and 28 more;
``rest_estimate_sweep.json``, ``rest_estimate_trim.json``) look at the T-posed copies the default
turns: 2 of 40, a caped character read with its arms 36-39 degrees down and a winged one read with
its arms swept back. Dropping the sweep (``limbs="arms_side"``) turned 1 and read the A-posed arms
0.12 degrees [+0.05, +0.22] worse: the rule picks it, and it is the default (``REST_LIMBS``).
Leaving 10-30% of the mesh's samples out of the fit (a round "trim", run at commit 5090e17, whose
option has since been taken out) turned 3-5: the rule kept none. A round "t_test" (run at commit 52f074d,
``rest_estimate_t_test.json``, its option since taken out: when the arms are read turned, a second fit with the upper
arms held at the T-pose, the character read as T-posed if that fit ends within a margin of the estimate's distance)
changed no reading at any margin from 1% to 10%: the caped copy's held fit is more than 10% farther.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.rest_estimate import drawn_rests, rested_copy  # noqa: E402

#: Each round's settings (steps, samples each side, race: the step after which only the closest start
#: goes on, None for never; limbs); the first of a round is the setting it was run against (the reference).
#: Round "steps" chose 100 steps (``rest_estimate_speed.json``); round "race" asks how soon the three
#: starts can be cut to one (``rest_estimate_speed_race.json``).
#: Round "sweep" (run with more characters) asks whether dropping the upper arms' forward or backward
#: sweep (``limbs="arms_side"``) turns fewer T-posed copies.
ROUNDS = {"steps": [(200, 2000, None, "arms"), (200, 1000, None, "arms"), (100, 2000, None, "arms"),
                    (100, 1000, None, "arms"), (200, 500, None, "arms"), (100, 500, None, "arms"),
                    (50, 1000, None, "arms")],
          "race": [(100, 2000, None, "arms"), (100, 2000, 40, "arms"), (100, 2000, 20, "arms"),
                   (100, 2000, 10, "arms"), (100, 2000, 5, "arms")],
          "sweep": [(100, 2000, None, "arms"), (100, 2000, None, "arms_side")]}
RECORDS = {"steps": "rest_estimate_speed", "race": "rest_estimate_speed_race", "sweep": "rest_estimate_sweep"}
KEYS = ("steps", "points", "race", "limbs")
ARM_MARGIN_DEGREES = 1.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12)
    parser.add_argument("--round", choices=sorted(ROUNDS), default="sweep")
    args = parser.parse_args(argv)
    SETTINGS = ROUNDS[args.round]
    from tqdm.auto import tqdm

    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.metrics import bootstrap_interval, paired_difference
    from zpt_lib.pipeline import load_models
    from zpt_lib.rest import estimate_rest

    models = load_models()
    prior = models.prior
    characters, _ = validation_pairs(args.characters, 1)
    copies = []
    for character, kind, angles in drawn_rests(characters):  # the same copies as rest_estimate.py
        bare, _ = rested_copy(character, angles, f"{character.name}_{kind}")
        copies.append((character.name, kind, angles["arms"], bare))
    rows = []
    with tqdm(total=len(SETTINGS) * len(copies), desc="rest estimates", unit="fit") as bar:
        for steps, points, race, limbs in SETTINGS:
            for name, kind, arms, bare in copies:
                start = time.perf_counter()
                estimate = estimate_rest(bare.vertices, bare.faces, models.driving_body, prior, steps=steps,
                                         points=points, cache=False, race=race, limbs=limbs)
                seconds = time.perf_counter() - start
                read = estimate.upper_arm_degrees()
                rows.append({"steps": steps, "points": points, "race": race, "limbs": limbs, "character": name,
                             "rest": kind, "arms": arms,
                             "estimated_arms": read, "arm_error": float(np.mean([abs(read[s] - arms) for s in read])),
                             "turned": estimate.turned(prior), "seconds": seconds})
                bar.update()

    def of(setting, kind):
        return [r for r in rows if tuple(r[k] for k in KEYS) == setting and r["rest"] == kind]

    reference = SETTINGS[0]
    summary = []
    for setting in SETTINGS:
        errors = [r["arm_error"] for r in of(setting, "A")]
        extra_turned = sum(len(set(r["turned"]) - set(ref["turned"])) for r, ref in zip(of(setting, "T"),
                                                                                       of(reference, "T")))
        summary.append({**dict(zip(KEYS, setting)),
                        "seconds": float(np.mean([r["seconds"] for r in of(setting, "A") + of(setting, "T")])),
                        "arm_error_A": float(np.mean(errors)), "arm_error_A_interval": bootstrap_interval(errors),
                        "arm_error_A_vs_reference": paired_difference(errors,
                                                                      [r["arm_error"] for r in of(reference, "A")]),
                        "arm_error_T": float(np.mean([r["arm_error"] for r in of(setting, "T")])),
                        "t_copies_turned": sum(bool(r["turned"]) for r in of(setting, "T")),
                        "t_limbs_turned_beyond_reference": extra_turned})
    within = [s for s in summary if s["arm_error_A_vs_reference"]["interval"][1] <= ARM_MARGIN_DEGREES]
    if args.round == "sweep":  # the fewest T-posed copies turned; a tie keeps the reference
        chosen = min(within, key=lambda s: s["t_copies_turned"])
    else:
        chosen = min([s for s in within if s["t_limbs_turned_beyond_reference"] == 0], key=lambda s: s["seconds"])
    written = record(RECORDS[args.round], {
        "pool": "stylized validation characters, each at a drawn rest (A) and at its T-pose (T), as rest_estimate.py",
        "characters": args.characters, "round": args.round,
        "reference": dict(zip(KEYS, reference)),
        "rule": ("the setting that turns the fewest T-posed copies (a tie keeps the reference)"
                 if args.round == "sweep"
                 else "the fastest setting that turns no limb on a T-posed copy beyond the reference's")
                + f", among those whose paired A-posed arm-angle error against the reference has its upper end "
                  f"<= +{ARM_MARGIN_DEGREES:g} degree",
        "summary": summary, "chosen": {k: chosen[k] for k in KEYS}, "rows": rows})
    print(f"{'limbs':>9s} {'steps':>5s} {'samples':>7s} {'race':>4s} {'seconds':>7s}  {'A arm error':>11s}  vs reference [interval]  "
          "T arm error  T copies turned")
    for s in summary:
        low, high = s["arm_error_A_vs_reference"]["interval"]
        print(f"{s['limbs']:>9s} {s['steps']:5d} {s['points']:7d} {str(s['race'] or '-'):>4s} {s['seconds']:7.2f}  {s['arm_error_A']:11.2f}  "
              f"{s['arm_error_A_vs_reference']['mean']:+.2f} [{low:+.2f}, {high:+.2f}]  {s['arm_error_T']:11.2f}  "
              f"{s['t_copies_turned']:d}")
    print(f"chosen: {chosen['steps']} steps, {chosen['points']} samples, race {chosen['race']}, limbs "
          f"{chosen['limbs']}; written {written}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
