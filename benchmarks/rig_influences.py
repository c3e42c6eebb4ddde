"""How much of each vertex's skin weight the exported rig's 4-influence cut drops, with M's weights and with bone heat's mixed in.

The exported rig (``zpt_lib.rig_export``) keeps each vertex's 4 largest weights, as glTF's one
``JOINTS_0`` / ``WEIGHTS_0`` pair and most engines want. Session 30's gate found the rig's real ELS
measurably lower with bone heat's tuned quarter share (``eval_compare_session30_rig_export.json``,
-0.008 [-0.015, -0.003]) while ours' was not. A guess: mixing two sources of weights whose largest
joints differ spreads a vertex over more joints, so the cut drops more of its weight. This counts it
on the two real validation characters (``zpt_lib.train.REAL_SHAPE_TRAINING``; the test pools and the
real suite are not read), the weights tuned by TTT on the rig's exercise poses, as ``zpt rig`` does:
the mean mass dropped per vertex, its 95th percentile, the share of vertices losing more than 0.1,
and how many joints hold more than 0.01 of a vertex. No posing, no PMD: a diagnosis, not a choice.

    python benchmarks/rig_influences.py    # -> benchmarks/results/rig_influences.json

Session 30 (2-core AMD EPYC, 1 minute): the guess holds on both. With bone heat's tuned quarter share the cut drops
more: the adventurer 0.4% -> 1.3% of a vertex's weight on average (more than 0.1 on 0.6% -> 4.0% of the vertices),
the witch 3.2% -> 5.9% (11.2% -> 20.0%); the joints holding more than 0.01 of a vertex 2.35 -> 3.34 and 2.80 -> 4.45.
Not yet shown: that this is what costs the rig's ELS (a rig with 8 influences, glTF's ``JOINTS_1``, would tell).

``--posed`` (session 31) poses the rigs instead: the 4 influences cut (today's ``keep_largest``) or refitted
(``zpt_lib.rig_export.fitted_influences``: the same 4 joints, their weights chosen by least squares so that
plain LBS over the tuning poses moves each vertex as all its weights do), and, as the reference no
4-influence file can reach, all the weights kept. Pools as ``benchmarks/joint_fit.py`` (the two real
validation characters at their rest, posed by their own rigs; the same two re-posed into A-poses, the rest
estimated; game-like, stylized and clothed validation characters; 8 validation clip frames each), every
rig made as ``zpt eval``'s ``rig_export`` row makes it (M's weights tuned by TTT over the pair's poses,
rigid pieces bound) with today's defaults. PMD and ELS against GT, and each rig's mean distance to the
all-weights rig. The test pools and the real suite are not read.

The rule, fixed before the run: "fitted" becomes the rig's default (``rig_export.INFLUENCES``) when on every
pool the 95% paired interval of its PMD difference against "cut" stays below +1% of cut's PMD and that of
its ELS difference above -0.002, and on at least one pool it gains by as much: the PMD interval wholly
below -1% of cut's PMD, or the ELS interval wholly above +0.002. (First written with "the PMD interval
wholly below zero" as the gain; a 2-frame smoke run, one character a pool, showed PMD differences of a
ten-thousandth with intervals that narrow, so the gain was given the margins' size before the run.)
``--weights heat`` makes the rigs from bone heat's tuned quarter share (``prepare(weights="heat")``), the
setting under which session 30's gate found the rig's real ELS lower (a diagnosis: the rule chooses for
the default weights only).

    python benchmarks/rig_influences.py --posed [--weights field|heat] [--characters 12] [--frames 8]
        # -> rig_influences_posed.json, rig_influences_posed_heat.json

Session 31 (2-core AMD EPYC, 12 characters a generated pool, 8 frames; about 5 minutes each): **the cut stays**.
With M's weights the refit is nearer the all-weights rig everywhere (real 0.230 -> 0.164 PMD units, the
generated pools 0.004 -> 0.002) but not nearer GT: real PMD +0.018 [-0.000, +0.036] (above the +1% margin's
0.034; every weight kept is farther from GT still, 3.446 against the cut's 3.390), real-rested +0.001
[+0.000, +0.002], the generated pools within +-0.0005; ELS +0.006 [-0.000, +0.011] on the real two, level
elsewhere. Not admissible and no gain. With bone heat's tuned share the cut does cost the real characters'
surface: ELS 0.9569 cut, 0.9609 every weight kept (so part of session 30's -0.008 is the 4-influence limit,
as guessed), but the refit, which matches positions, not the surface, gets none of it back (0.9569); PMD
+0.05 [-0.00, +0.10] real, stylized -0.010 [-0.027, +0.001]. What would get it back: more than 4
influences (glTF's ``JOINTS_1`` / ``WEIGHTS_1``), for engines that read them.

Session 33: that option exists (``zpt rig --joints-per-vertex 8``), and the posed round has its variant, "8 cut"
(the 8 largest kept), reported against the cut, not ruled on (a choice for engines, 4 stays the default):
``--posed --record rig_influences_posed_eight`` and ``--posed --weights heat --record rig_influences_posed_eight_heat``
(2-core AMD EPYC, 5 minutes each). With M's weights: the two real characters' ELS +0.0095 [+0.0001, +0.0190], PMD
+0.008 [-0.001, +0.016] (no measurable difference); the generated pools within +-0.001 in both. With bone heat's
tuned share: ELS higher on every pool but the game-like (real +0.0034 [+0.0008, +0.0059], A-posed +0.0020 [+0.0008,
+0.0042], clothed +0.0005), PMD no measurable difference anywhere (real +0.046 [-0.002, +0.094]). The other variants'
figures repeat session 31's.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def dropped_by_the_cut(weights, k: int) -> dict:
    """What keeping the ``k`` largest of each row of ``weights`` (N, J) drops."""
    largest = np.sort(np.asarray(weights, np.float64), axis=1)[:, ::-1]
    dropped = 1.0 - largest[:, :k].sum(1)
    return {"mean": float(dropped.mean()), "p95": float(np.percentile(dropped, 95)),
            "share_over_0.1": float((dropped > 0.1).mean()), "joints_over_0.01": float((largest > 0.01).sum(1).mean())}


#: the rule's margins (fixed before the run): PMD interval upper end below this share of cut's PMD,
#: ELS interval lower end above minus this
POSED_MARGIN = {"pmd_share": 0.01, "els": 0.002}
RIG_VARIANTS = ("cut", "fitted", "8 cut", "all weights")


def rig_variants(models, ready, field_codes) -> dict:
    """The character's rig weights (N, J) as ``zpt eval``'s ``rig_export`` makes them, tuned over
    ``field_codes``' tuning poses: the 4 largest kept, the 4 refitted, the 8 largest kept
    (``zpt rig --joints-per-vertex 8``), and all of them."""
    import torch

    from zpt_lib.rig_export import bind_rigid_pieces, fitted_influences, keep_largest, mesh_pieces, skinning_weights
    from zpt_lib.ttt import TTTConfig, tuning_poses

    subject, prior = ready.subject, models.prior
    tuning = tuning_poses(field_codes)
    weights = skinning_weights(models.field, subject, models.driving_body, tuning, TTTConfig.for_category("human"))
    weights, _ = bind_rigid_pieces(weights, mesh_pieces(subject.vertices, subject.faces), ready.parts)
    with torch.no_grad():
        rotations = prior.decode(torch.as_tensor(tuning)).numpy()
    joints = subject.joints[0].numpy()
    return {"cut": keep_largest(weights),
            "fitted": fitted_influences(weights, subject.vertices, joints, np.asarray(prior.config.parents), rotations),
            "8 cut": keep_largest(weights, 8),
            "all weights": weights.astype(np.float32)}


def rig_pose_inputs(ready, codes, given, prior) -> tuple:
    """(the pose codes the field is given, the rotations (T, J, 3, 3) the rig plays) of a validation
    case (``benchmarks.joint_fit.validation_cases``: ``given`` None for absolute poses), as ``zpt eval``'s
    ``rig_export`` row makes them."""
    import torch

    field_codes = ready.pose_codes(codes, prior) if given is None else given
    with torch.no_grad():
        rotations = prior.decode(torch.as_tensor(codes if given is None else given)).numpy()
    if given is None:  # absolute poses: the rig bound at the estimated rest plays them from there
        rotations = ready.pose_rotations(rotations, prior)
    return field_codes, rotations


def posed_round(characters: int, frames: int, weights: str, record_name: str) -> int:
    import torch
    from tqdm.auto import tqdm

    from benchmarks.joint_fit import POOLS, validation_cases
    from zpt_lib.evaluate import without_rig
    from zpt_lib.metrics import els, paired_difference, pmd
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.rig_export import Rig

    models = load_models()
    prior = models.prior
    cases, codes = validation_cases(characters, frames, prior)
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        ready = prepare(without_rig(character), models, weights=weights)  # otherwise today's defaults, as zpt eval
        field_codes, rotations = rig_pose_inputs(ready, codes, given, prior)
        joints, parents = ready.subject.joints[0].numpy(), np.asarray(prior.config.parents)
        posed = {name: Rig(character.vertices, character.faces, joints, parents, list(prior.config.joint_names),
                           weights).pose(rotations)
                 for name, weights in rig_variants(models, ready, field_codes).items()}
        row = {"pool": pool, "character": character.name}
        for name, p in posed.items():
            row[name] = {"pmd": pmd(p, truth), "els": els(p, truth, character.faces),
                         "to_all_weights": float(np.linalg.norm(p - posed["all weights"], axis=-1).mean() * 100)}
        rows.append(row)
        tqdm.write(f"{pool:11s} {character.name[:28]:28s} " + "  ".join(
            f"{v} {row[v]['pmd']:.3f}/{row[v]['els']:.4f}" for v in RIG_VARIANTS))
    pools, admissible, gains = {}, True, False
    for pool in POOLS:
        per = [r for r in rows if r["pool"] == pool]
        if not per:
            continue
        entry = {"characters": len(per)}
        for v in RIG_VARIANTS:
            entry[v] = {m: float(np.mean([r[v][m] for r in per])) for m in ("pmd", "els", "to_all_weights")}
        entry["fitted - cut"] = {m: paired_difference([r["fitted"][m] for r in per], [r["cut"][m] for r in per])
                                 for m in ("pmd", "els")}
        entry["8 cut - cut"] = {m: paired_difference([r["8 cut"][m] for r in per], [r["cut"][m] for r in per])
                                for m in ("pmd", "els")}  # reported, not ruled on: an option, not a default
        e8 = entry["8 cut - cut"]
        print(f"{pool:11s} 8 cut - cut: PMD {e8['pmd']['mean']:+.4f} [{e8['pmd']['interval'][0]:+.4f}, "
              f"{e8['pmd']['interval'][1]:+.4f}] ELS {e8['els']['mean']:+.4f} [{e8['els']['interval'][0]:+.4f}, "
              f"{e8['els']['interval'][1]:+.4f}]")
        d = entry["fitted - cut"]
        entry["not worse"] = bool(d["pmd"]["interval"][1] < POSED_MARGIN["pmd_share"] * entry["cut"]["pmd"]
                                  and d["els"]["interval"][0] > -POSED_MARGIN["els"])
        admissible &= entry["not worse"]
        gains |= (d["pmd"]["interval"][1] < -POSED_MARGIN["pmd_share"] * entry["cut"]["pmd"]
                  or d["els"]["interval"][0] > POSED_MARGIN["els"])
        pools[pool] = entry
        print(f"{pool:11s} ({len(per)}) " + "  ".join(f"{v} {entry[v]['pmd']:.3f}/{entry[v]['els']:.4f} "
                                                      f"(to all {entry[v]['to_all_weights']:.3f})" for v in RIG_VARIANTS)
              + f"  fitted - cut: PMD {d['pmd']['mean']:+.4f} [{d['pmd']['interval'][0]:+.4f}, {d['pmd']['interval'][1]:+.4f}]"
              f" ELS {d['els']['mean']:+.4f} [{d['els']['interval'][0]:+.4f}, {d['els']['interval'][1]:+.4f}]")
    chosen = "fitted" if admissible and gains and weights == "field" else "cut"
    print(f"chosen: {chosen} (not worse on every pool: {admissible}; measurably lower PMD somewhere: {gains})")
    print("wrote", record(record_name, {"frames": frames, "characters_per_pool": characters, "margin": POSED_MARGIN,
                                       "weights": weights, "admissible": bool(admissible), "gains": bool(gains),
                                       "torch_threads": torch.get_num_threads(), "pools": pools, "chosen": chosen,
                                       "rows": rows}))
    return 0


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--posed", action="store_true", help="pose the rigs (cut, refitted, all weights) on the "
                                                             "validation pools")
    parser.add_argument("--characters", type=int, default=12, help="with --posed: characters per generated pool")
    parser.add_argument("--frames", type=int, default=8, help="with --posed: validation clip frames")
    parser.add_argument("--weights", choices=("field", "heat"), default="field",
                        help="with --posed: the weights the rig starts from (prepare(weights=...))")
    parser.add_argument("--record", default=None)
    args = parser.parse_args(argv)
    if args.posed:
        return posed_round(args.characters, args.frames, args.weights,
                           args.record or ("rig_influences_posed" + ("_heat" if args.weights == "heat" else "")))
    return dropped(args.record or "rig_influences")


def dropped(record_name: str) -> int:
    from zpt_lib.config import REALDATA
    from zpt_lib.evaluate import without_rig
    from zpt_lib.io import load_character
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.rig_export import MAX_INFLUENCES, exercise_poses, skinning_weights
    from zpt_lib.train import REAL_SHAPE_TRAINING
    from zpt_lib.ttt import TTTConfig

    models = load_models()
    codes = exercise_poses(models.prior)
    rows = []
    for name in REAL_SHAPE_TRAINING:
        character = load_character(REALDATA / name)
        for weights in ("field", "heat"):
            ready = prepare(without_rig(character), models, weights=weights)
            tuned = skinning_weights(models.field, ready.subject, models.driving_body, codes,
                                     TTTConfig.for_category("human"))
            row = {"character": character.name, "weights": weights, **dropped_by_the_cut(tuned, MAX_INFLUENCES)}
            rows.append(row)
            print(f"{character.name:18s} {weights:5s} dropped: mean {row['mean']:.3f}, p95 {row['p95']:.3f}, "
                  f"> 0.1 on {100 * row['share_over_0.1']:.1f}%; joints > 0.01: {row['joints_over_0.01']:.2f}")
    print("wrote", record(record_name, {"influences": MAX_INFLUENCES, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
