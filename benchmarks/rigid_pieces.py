"""Which separate pieces the exported rig binds rigidly, under the decoder's parts and the skeleton's.

``zpt_lib.rig_export.bind_rigid_pieces`` binds a piece (all but the largest) rigidly to the joint
carrying most of its weight when the parts put at least 90% of it in one part. Session 33's gate of
``prepare(parts="auto")`` found the exported rig's game-like PMD higher with the skeleton's parts
(+0.09 [+0.02, +0.19], ``eval_compare_session33_parts_auto_rig_export.json``). This counts, on the
game-like *validation* characters (the test pools are not read), the pieces bound under each source of
parts, how many of their vertices GT skins rigidly (largest GT weight >= 0.99), and whether the joint
they are bound to (M's untuned weights) is GT's (by name).

    python benchmarks/rigid_pieces.py [--characters 6]

Session 33 (2-core AMD EPYC, 6 characters, 1.5 minutes, ``rigid_pieces.json``): the skeleton's parts bind 61
pieces against the decoder's 32 (game_validation_105000: 1 -> 12, 105005: 2 -> 14), GT skins them rigidly too (all
wholly but one, 92% of whose vertices are), and 59 of the 61 are bound to GT's joint: the rigid binding is right in
kind, and why it costs the rig PMD on the game-like test suite was not found here.
"""

from __future__ import annotations

import argparse

import numpy as np

from _record import record


def bound_pieces(pieces, parts, min_share: float = 0.9) -> list:
    """The pieces :func:`zpt_lib.rig_export.bind_rigid_pieces` binds under ``parts``."""
    sizes = np.bincount(pieces)
    return [int(k) for k in np.flatnonzero(sizes) if k != np.argmax(sizes)
            and np.bincount(parts[pieces == k]).max() / sizes[k] >= min_share]


def character_row(character, models) -> dict:
    from zpt_lib.evaluate import without_rig
    from zpt_lib.geometry import mesh_pieces
    from zpt_lib.pipeline import prepare
    from zpt_lib.rig_export import skinning_weights

    pieces = mesh_pieces(character.vertices, character.faces)
    gt_rigid = character.skin_weights.max(1) >= 0.99
    row = {"character": character.name, "pieces": int(pieces.max() + 1)}
    for source in ("decoder", "bones"):
        prepared = prepare(without_rig(character), models, parts=source)
        weights = skinning_weights(models.field, prepared.subject, models.driving_body)
        bound = bound_pieces(pieces, prepared.parts)
        names = models.prior.config.joint_names
        same = [names[int(np.argmax(weights[pieces == k].sum(0)))]
                == character.joint_names[int(np.argmax(character.skin_weights[pieces == k].sum(0)))] for k in bound]
        row[source] = {"bound": len(bound), "bound_to_gt_joint": int(sum(same)),
                       "gt_rigid_share": float(np.mean([gt_rigid[pieces == k].mean() for k in bound])) if bound else None}
    return row


def main() -> int:
    from data_gen import game
    from zpt_lib.pipeline import load_models

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--characters", type=int, default=6)
    args = parser.parse_args()
    models = load_models()
    rows = []
    for seed in game.pool_seeds("validation", args.characters):
        rows.append(character_row(game.make_game(game.sample_game_recipe(seed, "validation")), models))
        r = rows[-1]
        print(f"{r['character']}: {r['pieces']} pieces; bound rigidly, decoder's parts {r['decoder']['bound']}, "
              f"skeleton's {r['bones']['bound']} ({r['bones']['bound_to_gt_joint']} to GT's joint, "
              f"GT-rigid share {r['bones']['gt_rigid_share']})", flush=True)
    totals = {s: {k: sum(r[s][k] for r in rows) for k in ("bound", "bound_to_gt_joint")} for s in ("decoder", "bones")}
    print("totals:", totals)
    print("wrote", record("rigid_pieces", {"pool": "game validation", "characters": rows, "totals": totals}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
