"""Which of the rest estimate's starts wins on the T-posed validation copies it misreads (a diagnosis, not a choice).

``benchmarks/rest_estimate_speed.py --round sweep --characters 40`` found T-posed validation copies
that ``zpt_lib.rest.estimate_rest`` reads as resting otherwise (a caped character with its arms
read 36-39 degrees down). One idea for them: when the fit from the T-pose start ends nearly as close
as the best one, keep the T-pose. This script asks whether that could help: it fits each start of
``zpt_lib.rest.START_ARMS`` on its own (as the estimate does, all at once, the starts independent)
for every T-posed copy the sweep round's record shows turned under the default limbs, and reports
each start's final chamfer distance and where its upper arms end.

    python benchmarks/rest_starts.py

Result: ``benchmarks/results/rest_starts.json``. On the caped character (stylized_validation_35021)
the T-pose start already ends closest, with its arms fallen 36-39 degrees into the cape: the
misreading is that fit's, and preferring the T-pose start would change nothing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


from benchmarks._record import record  # noqa: E402
from benchmarks.rest_estimate import drawn_rests, rested_copy  # noqa: E402

SWEEP_RECORD = Path(__file__).resolve().parent / "results" / "rest_estimate_sweep.json"


def misread_t_copies() -> tuple[int, list]:
    """(characters of the sweep round, names of the T-posed copies turned under the default limbs)."""
    from zpt_lib.rest import REST_LIMBS

    sweep = json.loads(SWEEP_RECORD.read_text())["metrics"]
    names = sorted({r["character"] for r in sweep["rows"]
                    if r["rest"] == "T" and r["limbs"] == REST_LIMBS and r["turned"]})
    return sweep["characters"], names


def main(argv=None) -> int:
    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.pipeline import load_models
    from zpt_lib.rest import REST_LIMBS, START_ARMS, estimate_rest

    count, wanted = misread_t_copies()
    models = load_models()
    prior = models.prior
    characters, _ = validation_pairs(count, 1)
    rows = []
    for character, kind, angles in drawn_rests(characters):  # the copies of rest_estimate_speed.py
        if kind != "T" or character.name not in wanted:
            continue
        bare, _ = rested_copy(character, angles, f"{character.name}_T")
        for arms in START_ARMS:
            fit = estimate_rest(bare.vertices, bare.faces, models.driving_body, prior, starts=(arms,), cache=False)
            rows.append({"character": character.name, "start_arms": arms, "chamfer": fit.chamfer,
                         "arms_below_horizontal": fit.upper_arm_degrees()})
    for name in wanted:
        mine = [r for r in rows if r["character"] == name]
        best = min(r["chamfer"] for r in mine)
        for r in mine:
            r["closest"] = r["chamfer"] == best
            arms = r["arms_below_horizontal"]
            print(f"{name} start {r['start_arms']:4.0f}: chamfer {r['chamfer']:.5f}{' (closest)' if r['closest'] else ''}"
                  f", arms end {arms['Left']:.1f} / {arms['Right']:.1f} degrees below horizontal")
    written = record("rest_starts", {"pool": "T-posed stylized validation copies the sweep round shows turned",
                                     "limbs": REST_LIMBS, "rows": rows})
    print(f"written {written}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
