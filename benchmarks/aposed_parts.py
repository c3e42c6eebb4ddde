"""A validation case where the shape decoder is confidently wrong, as it is on the real Knight.

On the Knight (a real test character) the skeleton's parts alone are right on 51.7% of the vertices and the
decoder's on 6.6%, but their product (``zpt_lib.parts.parts_with_bones``, ``prepare(parts="bones")``) on
only 20.6%: the decoder is sure of its wrong parts, and the product keeps them (notebook 03, section 3).
No validation pool showed this (every one is read well by the decoder), so no rule chosen on them could say
when to trust the bones over it. This looks for one: the game-like *validation* characters at their T-pose
and re-posed by their own rigs into an A-pose (arms 60 degrees down, elbows 15, thighs and knees 8, as
``benchmarks/joint_fit.py``'s A-posed real copies), bare meshes normalised as a loaded file is. Per
character: parts right (against GT) for the decoder's, the bones' alone (bone heat on the fitted joints,
merged by bone name, as GT parts are from GT weights) and the product, and the decoder's
mean top probability. A diagnosis, not a choice: the test pools and the real suite are not read.

    python benchmarks/aposed_parts.py [--characters 8]     # -> benchmarks/results/aposed_parts.json

Session 33 (2-core AMD EPYC, 8 characters, 2 minutes): **the A-posed copies are that case**. At the T-pose the
product is best (decoder 77.6% [67.5, 88.3], bones alone 80.9%, both 91.7% [88.6, 94.7]); A-posed, the decoder
falls to 34.3% [24.7, 41.9] and stays sure of itself (game_validation_105005: 5.9% right at a mean top
probability of 0.97), the bones alone keep 61.9% [51.8, 70.0], and the product only 41.9% [29.0, 54.1], the
Knight's pattern. Its top probability does not flag the failure; where the decoder and the bones disagree might.
A pool to choose a trust-the-bones rule on, with its rule written before.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

#: the A-pose the characters are re-posed into (degrees, ``zpt_lib.rest.rest_rotations``)
A_POSE = {"arms": 60.0, "elbows": 15.0, "thighs": 8.0, "knees": 8.0}


def a_posed(character):
    """``character`` re-posed by its own rig into :data:`A_POSE`: a bare mesh, normalised as a loaded file."""
    from zpt_lib.character import Character
    from zpt_lib.geometry import normalise
    from zpt_lib.rest import rest_rotations
    from zpt_lib.skeleton import pose_character

    rotations = rest_rotations(list(character.joint_names), **A_POSE)[None]
    vertices, _ = normalise(pose_character(character, rotations)[0].astype(np.float32))
    return Character(np.asarray(vertices, np.float32), character.faces, name=f"{character.name}_arms60")


def part_sources(bare, truth, models) -> dict:
    """Parts right (%) of the decoder's, the bones' alone and their product on ``bare``, and the
    decoder's mean top probability."""
    from benchmarks.carried_parts import decoder_probabilities, skeleton_heat
    from zpt_lib.parts import parts_from_weights
    from zpt_lib.pipeline import prepare

    both = prepare(bare, models, parts="bones")
    decoder = decoder_probabilities(models, both)
    alone = parts_from_weights(skeleton_heat(models, bare, both), models.prior.config.joint_names)
    found = {"decoder": decoder.argmax(1), "bones alone": alone, "both": both.parts}
    return {**{k: float(100 * (p == truth).mean()) for k, p in found.items()},
            "decoder_top_probability": float(decoder.max(1).mean())}


def main() -> int:
    from data_gen import game
    from zpt_lib.metrics import bootstrap_interval
    from zpt_lib.pipeline import load_models

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--characters", type=int, default=8)
    args = parser.parse_args()
    models = load_models()
    rows = []
    for seed in game.pool_seeds("validation", args.characters):
        character = game.make_game(game.sample_game_recipe(seed, "validation"))
        for rest, bare in (("T-pose", character), ("A-pose", a_posed(character))):
            rows.append({"character": character.name, "rest": rest, **part_sources(bare, character.parts, models)})
            r = rows[-1]
            print(f"{r['character']} {rest}: decoder {r['decoder']:5.1f}%, bones alone {r['bones alone']:5.1f}%, "
                  f"both {r['both']:5.1f}% (decoder's mean top probability {r['decoder_top_probability']:.2f})",
                  flush=True)
    summary = {}
    for rest in ("T-pose", "A-pose"):
        per = [r for r in rows if r["rest"] == rest]
        summary[rest] = {k: {"mean": float(np.mean([r[k] for r in per])),
                             "interval": list(bootstrap_interval([r[k] for r in per]))}
                         for k in ("decoder", "bones alone", "both")}
        print(rest, ", ".join(f"{k} {v['mean']:.1f}% [{v['interval'][0]:.1f}, {v['interval'][1]:.1f}]"
                              for k, v in summary[rest].items()))
    print("wrote", record("aposed_parts", {"a_pose": A_POSE, "pool": "game validation", "summary": summary,
                                           "rows": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
