"""How far forward or back of the body's side plane may a resting upper arm be read (#18 item 2), chosen on the validation pool.

The rest estimate (``zpt_lib.rest.estimate_rest``) puts a limb back to our T-pose when its fit is
not a rest (:data:`zpt_lib.rest.PLAUSIBLE`): among others, an upper arm more than 20 degrees in front
of or behind the side plane. With ``limbs="arms_side"`` (the default) that sweep is dropped from the
reading anyway, so the limit only decides whether an arm is read at all; and a 20-degree limit was
never measured on rests whose arms are swept. Where the question came from (said plainly: the
real suite, read for a report): the four astronauts share one rig and one rest, three are read with
their arms 52-67 degrees down and swept back 13-18 degrees, and the fourth's fit swept back 22
degrees, past the limit, so it is read as a T-pose (``ours`` 24.6 against 11.5 with its rest known,
eval.json). So the choice is made here, on validation characters only.

Pool: the stylized *validation* characters of ``benchmarks/rest_estimate_speed.py`` (``--characters
40`` as its sweep round), each at its T-pose ("T"), at the drawn rest of ``rest_estimate.py`` ("A",
arms in the side plane) and at that drawn rest with the upper arms also turned about the vertical
axis by an angle drawn uniformly from -40 to +40 degrees ("S": arms hanging in front of or behind
the body, as many real characters rest). The fit is the same for every candidate (the limit reads
its result), so each copy is fitted once.

Round 1 (``--round 1``): the arm limit 20 degrees (today's, the reference), 30, 45 and none (90),
each reading the closest start's fit as today.
Round 2 (``--round 2``, written after round 1 and before it ran): the estimate reads the closest
start whose upper arms are plausible (``zpt_lib.rest.closest_plausible``, ``start_choice="plausible"``)
instead of putting the closest one's back to a T-pose, under the limits 20, 30 and 45; the reference
as in round 1.

The rule, fixed before round 1 and kept for round 2: a candidate is *admissible* when (1) it turns no limb on a T-posed
copy beyond the reference's, (2) on the A copies its paired arm-angle error against the reference
has the interval's upper end at most +1 degree (``rest_estimate_speed.py``'s margin), and (3) on
the S copies that interval's upper end is below zero (measurably better: a tie is not a win). The
chosen candidate is the admissible one with the lowest mean S error over the rounds; none admissible
keeps 20 and the closest start.

    python benchmarks/rest_arm_sweep.py [--characters 40] [--skip 0] [--round 1|2|3]

Results: ``benchmarks/results/rest_arm_sweep.json`` (round 1), ``rest_arm_sweep_round2.json``,
``rest_arm_sweep_round3.json``.

Round 1: none admissible. The T-posed copies as the reference (one turned by every limit, the same one);
the A copies unchanged; on the S copies 9.31 degrees of error at 20, 7.82 at 30 (-1.49 [-4.75, +1.77]),
7.20 at 45 and at 90 (-2.11 [-5.46, +1.24]): five swept copies read 26-40 degrees better (their arms
had been put back to a T-pose), and one, arms 1 degree down and swept 20 degrees forward, read 40
degrees down where the 20-degree limit had put its fit back to a T-pose, the right reading by luck.

Round 2: none admissible. Reading the closest plausible start turns more T-posed copies (3 at 20
degrees, 2 at 30 and 45, against the reference's 1: a T-posed copy's closest fit is implausible and
the next closest reads its arms hanging) and so fails the first clause; on the A copies it reads
0.46 degrees better [-1.38, +0.00]; on the S copies +2.39 [-2.68, +8.47] at 20, -2.39 [-6.17, +1.51]
at 30 and -3.56 [-7.24, +0.10] at 45. Both rounds' records hold every copy's reading. The default
stays (20 degrees, the closest start): the astronaut stays read as a T-pose.

Round 3 (``--round 3 --characters 120 --skip 40``, session 36, written before it ran): round 1's
candidates and the rule unchanged, on 120 *other* stylized validation characters (the 41st to the
160th of the pool; each copy drawn as it would be in one run over the first 160), because round 1's
intervals over 40 characters were too wide to say either way (S copies -2.11 [-5.46, +1.24] at 45
and 90). Said plainly: it was started knowing round 1's means, so it is a replication on a fresh
sample, not a new idea; a candidate admissible here but not in round 1 is reported with both.
(The astronaut would not change with it: it is also beyond the no-human check, ``zpt_lib.rest.
HUMAN_FIT_CHAMFER``, 0.0975 against 0.0942, and read as a T-pose for that.)

Round 3: none admissible, again for the first clause. On the S copies the wider limits are now
measurably better (30: -2.79 [-4.21, -1.49] degrees; 45 and 90, which read alike: -3.10 [-4.69,
-1.54]; 12.85 degrees of error at 20), the A copies unchanged (-0.01 [-0.22, +0.20]), but of the 120
T-posed copies the reference turns 10, 30 one more and 45 two more: a T-posed copy whose arm fit
swept past 20 degrees, put back to a T-pose by the limit, is read hanging under a wider one. The
default stays. What the next try needs is a reading that tells a swept A-pose from a T-pose whose fit
went wrong (the 10 T-posed copies the reference turns are the other half of that question).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.rest_estimate import drawn_rests, rested_copy  # noqa: E402

#: Each round's candidates, (the upper arms' sweep limit, which start is read); the first is the reference.
ROUNDS = {1: [(20.0, "closest"), (30.0, "closest"), (45.0, "closest"), (90.0, "closest")],
          2: [(20.0, "closest"), (20.0, "plausible"), (30.0, "plausible"), (45.0, "plausible")]}
ROUNDS[3] = ROUNDS[1]
RECORDS = {1: "rest_arm_sweep", 2: "rest_arm_sweep_round2", 3: "rest_arm_sweep_round3"}
REFERENCE = (20.0, "closest")
ARM_MARGIN_DEGREES = 1.0
SWEEP_RANGE = (-40.0, 40.0)


def copies(characters, skip: int = 0):
    """(character name, kind, drawn arm angle, sweep, bare copy) for the T, A and S copies of the
    characters after the first ``skip`` (whose draws are made, so each copy is drawn as in one run)."""
    rng = np.random.default_rng(4018)  # the sweeps' own draws: the A and T copies stay rest_estimate.py's
    out = []
    skipped = {character.name for character in characters[:skip]}
    for character, kind, angles in drawn_rests(characters):
        if character.name in skipped:
            if kind == "A":
                rng.uniform(*SWEEP_RANGE)
            continue
        bare, _ = rested_copy(character, angles, f"{character.name}_{kind}")
        out.append((character.name, kind, angles["arms"], 0.0, bare))
        if kind == "A":
            swept = {**angles, "sweep": float(rng.uniform(*SWEEP_RANGE))}
            bare, _ = rested_copy(character, swept, f"{character.name}_S")
            out.append((character.name, "S", angles["arms"], swept["sweep"], bare))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=40)
    parser.add_argument("--skip", type=int, default=0, help="leave out the pool's first SKIP characters")
    parser.add_argument("--round", type=int, choices=sorted(ROUNDS), default=2)
    args = parser.parse_args(argv)
    candidates = ROUNDS[args.round]
    from tqdm.auto import tqdm

    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.metrics import paired_difference
    from zpt_lib.pipeline import load_models
    from zpt_lib.rest import estimate_rest

    models = load_models()
    prior = models.prior
    characters, _ = validation_pairs(args.skip + args.characters, 1)
    rows = []
    for name, kind, arms, sweep, bare in tqdm(copies(characters, args.skip), desc="rest estimates", unit="copy"):
        for limit, choice in candidates:  # the first call fits (and caches the fit); the others read it
            estimate = estimate_rest(bare.vertices, bare.faces, models.driving_body, prior,
                                     limits={"arm_sweep": limit}, start_choice=choice)
            read = estimate.upper_arm_degrees()
            rows.append({"limit": limit, "start_choice": choice, "character": name, "rest": kind, "arms": arms, "sweep": sweep,
                         "estimated_arms": read, "arm_error": float(np.mean([abs(read[s] - arms) for s in read])),
                         "turned": estimate.turned(prior)})

    def of(candidate, kind):
        return [r for r in rows if (r["limit"], r["start_choice"]) == candidate and r["rest"] == kind]

    summary = []
    for candidate in candidates:
        extra = sum(len(set(r["turned"]) - set(ref["turned"])) for r, ref in zip(of(candidate, "T"), of(REFERENCE, "T")))
        versus = {kind: paired_difference([r["arm_error"] for r in of(candidate, kind)],
                                          [r["arm_error"] for r in of(REFERENCE, kind)]) for kind in ("A", "S")}
        summary.append({"limit": candidate[0], "start_choice": candidate[1], "t_limbs_turned_beyond_reference": extra,
                        "t_copies_turned": sum(bool(r["turned"]) for r in of(candidate, "T")),
                        **{f"arm_error_{kind}": float(np.mean([r["arm_error"] for r in of(candidate, kind)]))
                           for kind in ("T", "A", "S")},
                        "arm_error_A_vs_reference": versus["A"], "arm_error_S_vs_reference": versus["S"]})
    for s in summary:
        s["admissible"] = bool((s["limit"], s["start_choice"]) != REFERENCE and s["t_limbs_turned_beyond_reference"] == 0
                               and s["arm_error_A_vs_reference"]["interval"][1] <= ARM_MARGIN_DEGREES
                               and s["arm_error_S_vs_reference"]["interval"][1] < 0)
    admissible = [s for s in summary if s["admissible"]]
    best = min(admissible, key=lambda s: s["arm_error_S"]) if admissible else None
    chosen = (best["limit"], best["start_choice"]) if best else REFERENCE
    written = record(RECORDS[args.round], {
        "pool": ("stylized validation characters, each at its T-pose (T), at rest_estimate.py's drawn rest (A) and "
                 f"at that rest with the upper arms turned about the vertical axis by U{SWEEP_RANGE} degrees (S)"),
        "characters": args.characters, "skipped": args.skip, "round": args.round, "candidates": candidates, "reference": REFERENCE,
        "rule": ("admissible: no T-posed limb turned beyond the reference's; A-copies' paired arm error upper end "
                 f"<= +{ARM_MARGIN_DEGREES:g} degree; S-copies' paired arm error upper end < 0; chosen: the "
                 "admissible candidate with the lowest S error, else the reference"),
        "summary": summary, "chosen": chosen, "rows": rows})
    print(f"{'limit':>5s} {'start':>9s} {'T turned':>8s} {'T err':>6s} {'A err':>6s}  vs ref [interval]     {'S err':>6s}  vs ref [interval]"
          "      admissible")
    for s in summary:
        a, b = s["arm_error_A_vs_reference"], s["arm_error_S_vs_reference"]
        print(f"{s['limit']:5.0f} {s['start_choice']:>9s} {s['t_copies_turned']:8d} {s['arm_error_T']:6.2f} {s['arm_error_A']:6.2f}  "
              f"{a['mean']:+.2f} [{a['interval'][0]:+.2f}, {a['interval'][1]:+.2f}]  {s['arm_error_S']:6.2f}  "
              f"{b['mean']:+.2f} [{b['interval'][0]:+.2f}, {b['interval'][1]:+.2f}]  {s['admissible']}")
    print(f"chosen (this round): arm sweep limit {chosen[0]:g} degrees, the {chosen[1]} start; written {written}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
