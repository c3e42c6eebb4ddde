"""How often bone heat's anchors name the joint the character's own skinning gives most weight, on the validation pools.

``benchmarks/ttt_bones.py`` (session 31) found a bone term that holds anchored points to their bone's motion
helping the real validation characters and costing the game-like pool; bone heat's weights and parts did the
same (``benchmarks/skin_weights.py`` round 4, ``benchmarks/carried_parts.py --bones``). This asks why, with no
posing: on game-like and stylized validation characters (whose GT weights are on our skeleton), per character,
the share of vertices anchored (:func:`zpt_lib.joint_fit.bone_anchors`, heat at least ``--confidence`` for one
joint), and among them the share whose anchor joint is the GT weights' largest, and whose anchor *part* is the
GT's, with the fitted joints (what the pipeline has) and with the GT joints (what bone heat does when the
joints are right), and the most common (GT part -> anchor part) confusions. A diagnosis, not a choice; the
test pools and the real suite are not read.

    python benchmarks/bone_anchors.py [--characters 12] [--confidence 0.8]    # -> results/bone_anchors.json

Session 31 (2-core AMD EPYC, 3 minutes): on the game-like pool the anchors' part is the GT's on 63.5% of the
anchored vertices with the fitted joints and on **61.0% with the GT joints**: not the joint fit's fault. Most
confusions there are a limb's lower segment read as its upper one (a forearm anchored to the upper arm, a shin to
the thigh: the blocky limbs' surfaces near the elbow and knee lie nearer the upper bone than the GT's skinning
says); with the GT joints five of the twelve are under 45%. On the stylized pool 86.7% (GT joints 90.4%), nearly
all the rest the head's lower half anchored to the neck (the head's leaf bone is short, so much of a big head is
nearer the neck's segment). Both say where a geometric source of weights or anchors goes wrong on shapes M knows:
bone heat's leaf bones (a head's could run to the top of the mesh, as Pinocchio's do) and blocky limbs.

Session 32 found why the blocky limbs go wrong: every game-like character under 45% is built of primitives
(``data_gen.game.primitive_body``: one closed box or cylinder per segment, reaching from its joint to the next),
and a forearm's box that reaches back past the elbow lies nearer the upper arm's bone there, so heat from the upper
arm flows through the whole small box. Bone heat now has two changes (:func:`zpt_lib.joint_fit.heat_weights`'
defaults): a closed piece that holds some bones but not most is heated by those and the bones no piece holds
(:func:`zpt_lib.joint_fit.held_bones`), and a
leaf's bone runs to where it leaves the mesh. Each run now measures both (``plain``: as before; ``held``: now;
:data:`HEATS`), on the clothed pool too. Session 32 (3 minutes): anchors' part agreement with the fitted joints
game-like 63.5% -> 94.2% (GT joints 61.0% -> 97.5%), stylized 86.7% -> 89.0% (90.4% -> 92.3%), clothed 88.7% ->
89.5% (91.3% -> 92.7%); every vertex's largest weight's part, game-like 63.1% -> 83.6%, the others within 1 point.
Most of the stylized pool's remaining confusions are still a big head's lower half read as the neck: it lies
below the head joint, beside the neck's bone, where no leaf's length helps.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def agreement(anchors, gt_weights, joint_part) -> dict:
    """Anchored share, joint and part agreement with the GT weights' largest joint, top confusions."""
    anchored = anchors >= 0
    gt = np.asarray(gt_weights).argmax(1)[anchored]
    mine = anchors[anchored]
    confusions = Counter(zip(joint_part[gt][joint_part[gt] != joint_part[mine]],
                             joint_part[mine][joint_part[gt] != joint_part[mine]]))
    return {"anchored": float(anchored.mean()), "joint_agrees": float((mine == gt).mean()) if len(gt) else None,
            "part_agrees": float((joint_part[mine] == joint_part[gt]).mean()) if len(gt) else None,
            "top_confusions": [[f"{a} -> {b}", int(n)] for (a, b), n in confusions.most_common(3)]}


#: The bone heat compared: as sessions 29-31 had it (a leaf's bone half its parent's length, every
#: piece heated by every bone) and with session 32's two changes (leaves to the surface, pieces that
#: hold their own bones heated by those alone; :func:`zpt_lib.joint_fit.heat_weights`).
HEATS = {"plain": {"leaves_to_surface": False, "pieces_hold_bones": False},
         "held": {"leaves_to_surface": True, "pieces_hold_bones": True}}
POOLS = (("game", "game"), ("stylized", "human"), ("clothed", "clothed"))


def anchors_of(character, joints, parents, confidence: float, heat: dict):
    """Bone anchors as :func:`zpt_lib.joint_fit.bone_anchors` makes them, with ``heat``'s settings."""
    from zpt_lib.joint_fit import bone_anchors, heat_weights

    weights = heat_weights(character.vertices, character.faces, joints, parents, visible=True, **heat)
    return bone_anchors(character.vertices, character.faces, joints, parents, confidence, weights), weights


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12)
    parser.add_argument("--confidence", type=float, default=0.8)
    args = parser.parse_args(argv)
    from benchmarks.shape_fit import validation_characters
    from zpt_lib import evaluate as E
    from zpt_lib.parts import CMU_BONE_TO_PART
    from zpt_lib.pipeline import load_models, prepare

    models = load_models()
    names, parents = models.prior.config.joint_names, models.prior.config.parents
    joint_part = np.array([CMU_BONE_TO_PART[n] for n in names])
    rows = []
    labels = [f"{heat}, {joints}" for heat in HEATS for joints in ("fitted joints", "GT joints")]
    for pool, kind in POOLS:
        for character in validation_characters(args.characters, kind):
            fitted = prepare(E.without_rig(character), models).subject.joints[0].numpy()
            row = {"pool": pool, "character": character.name}
            gt_parts = joint_part[np.asarray(character.skin_weights).argmax(1)]
            for heat, settings in HEATS.items():
                for label, joints in (("fitted joints", fitted), ("GT joints", character.joints)):
                    anchors, weights = anchors_of(character, joints, parents, args.confidence, settings)
                    row[f"{heat}, {label}"] = dict(agreement(anchors, character.skin_weights, joint_part),
                                                   largest_part_agrees=float((joint_part[weights.argmax(1)] ==
                                                                              gt_parts).mean()))
            rows.append(row)
            print(f"{pool:8s} {character.name:26s} part agrees " + "  ".join(
                f"{label} {100 * row[label]['part_agrees']:5.1f}%" for label in labels))
    pools = {}
    for pool, _ in POOLS:
        per = [r for r in rows if r["pool"] == pool]
        pools[pool] = {label: {k: float(np.mean([r[label][k] for r in per]))
                               for k in ("anchored", "joint_agrees", "part_agrees", "largest_part_agrees")}
                       for label in labels}
        for label, v in pools[pool].items():
            print(f"{pool:8s} mean, {label:22s}: anchored {100 * v['anchored']:.1f}%, joint agrees "
                  f"{100 * v['joint_agrees']:.1f}%, part agrees {100 * v['part_agrees']:.1f}%, every vertex's "
                  f"largest weight's part {100 * v['largest_part_agrees']:.1f}%")
    print("wrote", record("bone_anchors", {"confidence": args.confidence, "characters_per_pool": args.characters,
                                           "heats": HEATS, "pools": pools, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
