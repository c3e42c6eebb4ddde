"""What telling the rest buys (``zpt transfer --rest-arms``), on the validation pool.

An artist usually knows how their character rests (the angle its arms hang at is in their modelling
tool), and the estimate sometimes reads it wrong (a cape the arms fall into, a space suit whose arm fit
sweeps past the plausible). ``prepare(..., rest_arms=DEGREES)`` takes the upper arms' angle as told
(:func:`zpt_lib.rest.told_rest`), not read. This measures what that is worth, and what a guess 10
degrees off costs, against the estimate (the default), all else as ``zpt transfer`` does it.

Pool: the stylized *validation* characters of ``benchmarks/rest_estimate.py``, each at a rest drawn
from the range real characters rest in (upper arms 0-60 degrees down, elbows, thighs and knees a
little bent: ``data_gen.rests``; "A") and at its T-pose ("T"), given bare; the target poses are frames
of validation clips, absolute; GT is the character's own rig posed by them from its T-pose. Methods,
each through ``prepare`` and ``transfer`` (test-time training, one pose at a time): ``estimated`` (the
default), ``told`` (the drawn arm angle; 0 on the T copies), ``told 10 up`` and ``told 10 down`` (the
arms told 10 degrees higher or lower than they hang: a guess), ``do_nothing``. An angle within
``zpt_lib.rest.T_POSE_DEGREES`` (15) of a T-pose is read as one, told or estimated. Only the arms are told: the drawn
elbows, thighs and knees are read as straight by every method.

Nothing is chosen here (no default changes): the record says, per kind of copy, each method's PMD and
ELS with their intervals and the paired difference against ``estimated`` (95% bootstrap over
characters). Written before the run: telling is reported as *better* only where that interval is below
zero, as *no measurable difference* where it holds zero.

    python benchmarks/told_rest.py [--characters 30] [--frames 4]

Result: ``benchmarks/results/told_rest.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.rest_estimate import drawn_rests, rested_copy  # noqa: E402

GUESS_OFF_DEGREES = 10.0


def told_angles(drawn_arms: float) -> dict:
    """{method: the arm angle told (None: estimated)}; a guess stays inside what may be told."""
    from zpt_lib.rest import TOLD_ARMS

    clip = lambda a: float(np.clip(a, *TOLD_ARMS))  # noqa: E731
    return {"estimated": None, "told": drawn_arms, "told 10 up": clip(drawn_arms - GUESS_OFF_DEGREES),
            "told 10 down": clip(drawn_arms + GUESS_OFF_DEGREES)}


def score_copy(models, bare, codes, truth) -> dict:
    """{method: (PMD, ELS)} of one copy, each method's prepare and a transfer of each pose."""
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import prepare, transfer

    drawn = bare.meta["drawn_arms"]
    rest = np.broadcast_to(bare.vertices, truth.shape)
    out = {"do_nothing": (pmd(rest, truth), els(rest, truth, bare.faces))}
    for method, arms in told_angles(drawn).items():
        ready = prepare(bare, models, rest_arms=arms)
        posed = np.stack([transfer(ready, codes[i:i + 1], models=models, frame="normalised")[0]
                          for i in range(len(codes))])
        out[method] = (pmd(posed, truth), els(posed, truth, bare.faces))
    return {k: (float(p), float(e)) for k, (p, e) in out.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=30)
    parser.add_argument("--frames", type=int, default=4)
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.metrics import bootstrap_interval, paired_difference
    from zpt_lib.pipeline import load_models
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    models = load_models()
    characters, rotations = validation_pairs(args.characters, args.frames)
    codes = encode(models.prior, rotations)
    rows = []
    for character, kind, angles in tqdm(drawn_rests(characters), total=2 * len(characters), desc="rested copies"):
        bare, transform = rested_copy(character, angles, f"{character.name}_{kind}")
        bare.meta["drawn_arms"] = float(angles["arms"])
        truth = transform.to_normalised(pose_character(character, rotations).reshape(-1, 3)).reshape(
            len(rotations), -1, 3)
        rows.append({"character": character.name, "rest": kind, "angles": angles,
                     "scores": score_copy(models, bare, codes, truth)})
    methods = list(rows[0]["scores"])
    summary = {}
    for kind in ("A", "T"):
        per = [r for r in rows if r["rest"] == kind]
        base = {i: [r["scores"]["estimated"][i] for r in per] for i in (0, 1)}
        summary[kind] = {m: {"pmd": float(np.mean([r["scores"][m][0] for r in per])),
                             "pmd_interval": bootstrap_interval([r["scores"][m][0] for r in per]),
                             "els": float(np.mean([r["scores"][m][1] for r in per])),
                             "pmd_vs_estimated": paired_difference([r["scores"][m][0] for r in per], base[0]),
                             "els_vs_estimated": paired_difference([r["scores"][m][1] for r in per], base[1])}
                         for m in methods}
    verdict = {kind: {m: ("better" if s["pmd_vs_estimated"]["interval"][1] < 0 else
                          "worse" if s["pmd_vs_estimated"]["interval"][0] > 0 else "no measurable difference")
                      for m, s in summary[kind].items() if m.startswith("told")} for kind in summary}
    written = record("told_rest", {
        "pool": "stylized validation characters, each at a drawn rest (A) and at its T-pose (T), x validation clip frames",
        "characters": args.characters, "frames": args.frames, "guess_off_degrees": GUESS_OFF_DEGREES,
        "rule": "told is better where the paired PMD interval against estimated is below zero, worse where above, "
                "else no measurable difference; nothing is chosen",
        "summary": summary, "verdict": verdict, "per_character": rows})
    for kind in ("A", "T"):
        print(f"rest {kind}: {'method':12s} {'PMD':>6s} {'ELS':>7s}   vs estimated: PMD [interval]")
        for m, s in summary[kind].items():
            low, high = s["pmd_vs_estimated"]["interval"]
            print(f"        {m:12s} {s['pmd']:6.3f} {s['els']:7.4f}   {s['pmd_vs_estimated']['mean']:+.3f} "
                  f"[{low:+.3f}, {high:+.3f}]  {verdict[kind].get(m, '')}")
    print("written", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
