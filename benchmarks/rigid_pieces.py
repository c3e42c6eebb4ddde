"""Which separate pieces the exported rig binds rigidly, under the decoder's parts and the skeleton's.

``zpt_lib.rig_export.bind_rigid_pieces`` binds a piece (all but the largest) rigidly to the joint
carrying most of its weight when the parts put at least 90% of it in one part. Session 33's gate of
``prepare(parts="auto")`` found the exported rig's game-like PMD higher with the skeleton's parts
(+0.09 [+0.02, +0.19], ``eval_compare_session33_parts_auto_rig_export.json``). This counts, on the
game-like *validation* characters (the test pools are not read), the pieces bound under each source of
parts, how many of their vertices GT skins rigidly (largest GT weight >= 0.99), and whether the joint
they are bound to (M's untuned weights) is GT's (by name).

    python benchmarks/rigid_pieces.py [--characters 6]

``--posed``: the rigs posed, to find where the cost comes from. Cases as ``benchmarks/joint_fit.py``'s
validation pools (``--pools``, default game; 8 validation clip frames), every rig made as ``zpt eval``'s
``rig_export`` row makes it (M's weights tuned by TTT over the pair's poses, 4 influences), with the
decoder's or the skeleton's parts, and its rigid pieces bound or not. Paired PMD and ELS differences
against today's rig (the decoder's parts, bound). A diagnosis, not a choice: no default follows from it.

    python benchmarks/rigid_pieces.py --posed [--pools game] [--characters 12]   # -> rigid_pieces_posed.json

Session 33 (2-core AMD EPYC, 12 game-like validation characters, 8 frames, 2.5 minutes): on validation the
skeleton's parts, bound, are **no measurably different** in PMD from today's rig (+0.001 [-0.065, +0.071]) and
smoother (ELS +0.012 [+0.006, +0.020]); per character from -0.21 (105005) to +0.25 (105011): binding helps some
characters and hurts others by about as much. Not binding at all: PMD -0.012 [-0.037, +0.002] with the decoder's
parts, -0.016 [-0.042, -0.001] with the skeleton's, ELS -0.0008 either way. The validation pool did not foresee
the test suite's +0.09 [+0.02, +0.19].

Session 33 (2-core AMD EPYC, 6 characters, 1.5 minutes, ``rigid_pieces.json``): the skeleton's parts bind 61
pieces against the decoder's 32 (game_validation_105000: 1 -> 12, 105005: 2 -> 14), GT skins them rigidly too (all
wholly but one, 92% of whose vertices are), and 59 of the 61 are bound to GT's joint: the rigid binding is right in
kind, and why it costs the rig PMD on the game-like test suite was not found here.
"""

from __future__ import annotations

import argparse

import numpy as np

from _record import record


def character_row(character, models) -> dict:
    from zpt_lib.evaluate import without_rig
    from zpt_lib.geometry import mesh_pieces
    from zpt_lib.pipeline import prepare
    from zpt_lib.rig_export import rigid_pieces, skinning_weights

    pieces = mesh_pieces(character.vertices, character.faces)
    gt_rigid = character.skin_weights.max(1) >= 0.99
    row = {"character": character.name, "pieces": int(pieces.max() + 1)}
    for source in ("decoder", "bones"):
        prepared = prepare(without_rig(character), models, parts=source)
        weights = skinning_weights(models.field, prepared.subject, models.driving_body)
        bound = rigid_pieces(pieces, prepared.parts)
        names = models.prior.config.joint_names
        same = [names[int(np.argmax(weights[pieces == k].sum(0)))]
                == character.joint_names[int(np.argmax(character.skin_weights[pieces == k].sum(0)))] for k in bound]
        row[source] = {"bound": len(bound), "bound_to_gt_joint": int(sum(same)),
                       "gt_rigid_share": float(np.mean([gt_rigid[pieces == k].mean() for k in bound])) if bound else None}
    return row


#: (parts, rigid pieces bound) of each posed variant; the first is today's rig
POSED_VARIANTS = (("decoder", True), ("decoder", False), ("bones", True), ("bones", False))


def posed_rigs(character, truth, given, codes, models) -> dict:
    """{variant: {pmd, els}} of one validation case's rigs, :data:`POSED_VARIANTS`."""
    from benchmarks.rig_influences import rig_pose_inputs
    from zpt_lib.evaluate import without_rig
    from zpt_lib.geometry import mesh_pieces
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import prepare
    from zpt_lib.rig_export import Rig, bind_rigid_pieces, keep_largest, skinning_weights
    from zpt_lib.ttt import TTTConfig, tuning_poses

    prior, pieces, out = models.prior, mesh_pieces(character.vertices, character.faces), {}
    for source in ("decoder", "bones"):
        ready = prepare(without_rig(character), models, parts=source)
        field_codes, rotations = rig_pose_inputs(ready, codes, given, prior)
        tuned = skinning_weights(models.field, ready.subject, models.driving_body, tuning_poses(field_codes),
                                 TTTConfig.for_category("human"))  # TTT's volume term reads these parts
        for bound in (True, False):
            weights = bind_rigid_pieces(tuned, pieces, ready.parts)[0] if bound else tuned
            posed = Rig(character.vertices, character.faces, ready.subject.joints[0].numpy(),
                        np.asarray(prior.config.parents), list(prior.config.joint_names),
                        keep_largest(weights)).pose(rotations)
            out[f"{source}, {'bound' if bound else 'not bound'}"] = {"pmd": pmd(posed, truth),
                                                                      "els": els(posed, truth, character.faces)}
    return out


def posed_round(pools: list, characters: int, frames: int) -> int:
    from benchmarks.joint_fit import validation_cases
    from zpt_lib.metrics import paired_difference
    from zpt_lib.pipeline import load_models

    models = load_models()
    cases, codes = validation_cases(characters, frames, models.prior)
    rows = []
    for pool, character, truth, given, _ in cases:
        if pool in pools:
            rows.append({"pool": pool, "character": character.name, **posed_rigs(character, truth, given, codes, models)})
            print(f"{pool:11s} {character.name[:28]:28s} " + "  ".join(
                f"{k} {v['pmd']:.3f}/{v['els']:.4f}" for k, v in rows[-1].items() if isinstance(v, dict)), flush=True)
    names = [f"{s}, {'bound' if b else 'not bound'}" for s, b in POSED_VARIANTS]
    summary = {}
    for pool in pools:
        per = [r for r in rows if r["pool"] == pool]
        summary[pool] = {v: {m: paired_difference([r[v][m] for r in per], [r[names[0]][m] for r in per])
                             for m in ("pmd", "els")} for v in names[1:]}
        for v, d in summary[pool].items():
            print(f"{pool:11s} {v:18s} - {names[0]}: PMD {d['pmd']['mean']:+.3f} [{d['pmd']['interval'][0]:+.3f}, "
                  f"{d['pmd']['interval'][1]:+.3f}], ELS {d['els']['mean']:+.4f} [{d['els']['interval'][0]:+.4f}, "
                  f"{d['els']['interval'][1]:+.4f}]")
    print("wrote", record("rigid_pieces_posed", {"frames": frames, "characters_per_pool": characters,
                                                 "against": names[0], "pools": summary, "rows": rows}))
    return 0


def main() -> int:
    from data_gen import game
    from zpt_lib.pipeline import load_models

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--characters", type=int, default=None, help="game-like validation characters (default 6; "
                                                                      "with --posed: per pool, default 12)")
    parser.add_argument("--posed", action="store_true", help="pose the rigs: parts x bound or not")
    parser.add_argument("--pools", nargs="+", default=["game"], help="with --posed: benchmarks/joint_fit.py's pools")
    parser.add_argument("--frames", type=int, default=8)
    args = parser.parse_args()
    if args.posed:
        return posed_round(args.pools, args.characters or 12, args.frames)
    models = load_models()
    rows = []
    for seed in game.pool_seeds("validation", args.characters or 6):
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
