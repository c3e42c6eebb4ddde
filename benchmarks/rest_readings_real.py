"""How the rest estimate reads each real humanoid with a candidate race setting and with the default.

A check, not a choice: the settings are chosen on the validation pool
(``benchmarks/rest_estimate_speed.py``); this only says whether a change of them moved any reading
on the real characters (the upper arms' angles below horizontal and the limbs turned), and so
whether a recorded evaluation still describes what the code does there.

    python benchmarks/rest_readings_real.py --race 10

Result: ``benchmarks/results/rest_readings_real.json`` (race 10, the validation pool's pick, against
the default of running every start to the end): the same limbs turned on 12 of 13 characters, but
the arms moved by up to 15 degrees on the astronauts and the Cyberpunk robot, and the armless bee
mech was read with arms 33-36 degrees down (a T-pose by default). So ``REST_RACE`` stays off.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._record import record  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--race", type=int, required=True,
                        help="the candidate's race step (zpt_lib.rest.REST_RACE), read beside the default")
    args = parser.parse_args(argv)
    from zpt_lib import evaluate as E
    from zpt_lib.pipeline import load_models
    from zpt_lib.rest import REST_RACE, estimate_rest

    models = load_models()
    rows = []
    for name in E.REAL_HUMANOIDS:
        for character in E.real_characters([name]):
            bare = E.without_rig(character)
            read = {}
            for label, race in (("candidate", args.race), ("default", REST_RACE)):
                estimate = estimate_rest(bare.vertices, bare.faces, models.driving_body, models.prior, race=race)
                read[label] = {"arms": estimate.upper_arm_degrees(), "turned": estimate.turned(models.prior)}
            moved = max(abs(read["candidate"]["arms"][s] - read["default"]["arms"][s]) for s in ("Left", "Right"))
            rows.append({"character": character.name, **read, "arms_moved_degrees": moved,
                         "same_limbs_turned": read["candidate"]["turned"] == read["default"]["turned"]})
            print(f"{character.name:36s} arms moved {moved:5.2f} degrees, same limbs turned: "
                  f"{rows[-1]['same_limbs_turned']}")
    written = record("rest_readings_real", {"candidate": {"race": args.race}, "default": {"race": REST_RACE},
                                            "characters": len(rows), "rows": rows,
                                            "max_arms_moved_degrees": max(r["arms_moved_degrees"] for r in rows),
                                            "all_same_limbs_turned": all(r["same_limbs_turned"] for r in rows)})
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
