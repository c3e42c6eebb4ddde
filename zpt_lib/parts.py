"""The K body parts and the one table that merges skeleton bones into them.

The paper's part labels come from a body model's skinning; ours merge the 31 bones of Anny's
CMU-style rig into K = 20 SMPL-like parts (fingers and toes merge into hand and foot, as the
paper treats hands as rigid). A vertex's GT part is the argmax of its skin weights summed per
part (design section 5). Later issues add the bone-name maps of other rigs here.
"""

from __future__ import annotations

import numpy as np

PART_NAMES = [
    "pelvis", "abdomen", "spine", "chest", "neck", "head",
    "left_shoulder", "left_upper_arm", "left_lower_arm", "left_hand",
    "right_shoulder", "right_upper_arm", "right_lower_arm", "right_hand",
    "left_upper_leg", "left_lower_leg", "left_foot",
    "right_upper_leg", "right_lower_leg", "right_foot",
]
K = len(PART_NAMES)

#: The quadrupeds' parts (``data_gen.quadrupeds``): the trunk in three, neck, head (jaw, ears and
#: whatever sits on the head), tail, and each leg in three.
QUADRUPED_LEGS = ["front_left", "front_right", "back_left", "back_right"]
QUADRUPED_PART_NAMES = ["pelvis", "spine", "chest", "neck", "head", "tail",
                        *[f"{leg}_{seg}" for leg in QUADRUPED_LEGS for seg in ("upper_leg", "lower_leg", "foot")]]

#: category -> the parts its shape decoder predicts
CATEGORY_PART_NAMES = {"human": PART_NAMES, "quadruped": QUADRUPED_PART_NAMES}

#: Anny ``cmu_mb`` bone -> part (the merge table).
CMU_BONE_TO_PART = {
    "Hips": "pelvis", "LHipJoint": "pelvis", "RHipJoint": "pelvis",
    "LowerBack": "abdomen", "Spine": "spine", "Spine1": "chest",
    "Neck": "neck", "Neck1": "neck", "Head": "head",
    "LeftShoulder": "left_shoulder", "LeftArm": "left_upper_arm",
    "LeftForeArm": "left_lower_arm", "LeftHand": "left_hand", "LThumb": "left_hand",
    "LeftFingerBase": "left_hand", "LeftHandFinger1": "left_hand",
    "RightShoulder": "right_shoulder", "RightArm": "right_upper_arm",
    "RightForeArm": "right_lower_arm", "RightHand": "right_hand", "RThumb": "right_hand",
    "RightFingerBase": "right_hand", "RightHandFinger1": "right_hand",
    "LeftUpLeg": "left_upper_leg", "LeftLeg": "left_lower_leg",
    "LeftFoot": "left_foot", "LeftToeBase": "left_foot",
    "RightUpLeg": "right_upper_leg", "RightLeg": "right_lower_leg",
    "RightFoot": "right_foot", "RightToeBase": "right_foot",
}


#: Bone names of other rigs -> part: the Quaternius humanoids (``UpperArm.L``) and the Khronos
#: CesiumMan. Bones not listed here (fingers, toes, helpers) take the part of their nearest listed
#: ancestor (see :func:`rig_bone_to_part`); the root and IK helpers ("Root", "Bone", "PoleTarget")
#: fall back to the pelvis.
OTHER_RIG_BONE_TO_PART = {
    # Quaternius (KnightCharacter, Adventurer_male, Witch_female)
    "Hips": "pelvis", "Body": "pelvis", "Abdomen": "abdomen", "Torso": "spine", "Chest": "chest",
    "Neck": "neck", "Head": "head",
    "Shoulder.L": "left_shoulder", "UpperArm.L": "left_upper_arm", "LowerArm.L": "left_lower_arm",
    "Hand.L": "left_hand", "Palm.L": "left_hand", "Fist.L": "left_hand",
    "Shoulder.R": "right_shoulder", "UpperArm.R": "right_upper_arm", "LowerArm.R": "right_lower_arm",
    "Hand.R": "right_hand", "Palm.R": "right_hand", "Fist.R": "right_hand",
    "UpperLeg.L": "left_upper_leg", "LowerLeg.L": "left_lower_leg", "Foot.L": "left_foot",
    "UpperLeg.R": "right_upper_leg", "LowerLeg.R": "right_lower_leg", "Foot.R": "right_foot",
    # Khronos CesiumMan
    "Skeleton_torso_joint_1": "pelvis", "Skeleton_torso_joint_2": "spine", "torso_joint_3": "chest",
    "Skeleton_neck_joint_1": "neck", "Skeleton_neck_joint_2": "head",
    "Skeleton_arm_joint_L__4_": "left_upper_arm", "Skeleton_arm_joint_L__3_": "left_lower_arm",
    "Skeleton_arm_joint_L__2_": "left_hand",
    "Skeleton_arm_joint_R": "right_upper_arm", "Skeleton_arm_joint_R__2_": "right_lower_arm",
    "Skeleton_arm_joint_R__3_": "right_hand",
    "leg_joint_L_1": "left_upper_leg", "leg_joint_L_2": "left_lower_leg", "leg_joint_L_3": "left_foot",
    "leg_joint_L_5": "left_foot",
    "leg_joint_R_1": "right_upper_leg", "leg_joint_R_2": "right_lower_leg", "leg_joint_R_3": "right_foot",
    "leg_joint_R_5": "right_foot",
}


def sided_legs(table_left: dict) -> dict:
    """Expand ``{bone: part}`` written for the left side with ``{S}`` (L/R) and ``{side}`` (left/right)."""
    return {b.format(S=S, side=side): p.format(S=S, side=side)
            for b, p in table_left.items() for S, side in (("L", "left"), ("R", "right"))}


#: Bone names of real quadruped rigs -> quadruped part: the Quaternius animals (Husky, Wolf: one
#: shared 38-bone skeleton) and the Khronos Fox. Unlisted bones (IK targets, ear tips) take their
#: nearest listed ancestor's part, as for humans.
QUADRUPED_RIG_BONE_TO_PART = {
    # Quaternius animals
    "Body": "pelvis", "Back": "pelvis", "Torso": "spine", "Torso2": "chest", "Torso3": "chest",
    "Neck1": "neck", "Neck2": "neck", "Neck3": "neck", "Head": "head",
    **{f"Tail{i}": "tail" for i in range(1, 7)},
    **sided_legs({"Ear1.{S}": "head",
                       "FrontShoulder.{S}": "front_{side}_upper_leg", "FrontUpperLeg.{S}": "front_{side}_lower_leg",
                       "FrontLowerLeg.{S}": "front_{side}_foot", "BackShoulder.{S}": "pelvis",
                       "BackLeg.{S}": "back_{side}_upper_leg", "BackUpperLeg.{S}": "back_{side}_lower_leg",
                       "BackLowerLeg.{S}": "back_{side}_foot"}),
    # Khronos Fox
    "_rootJoint": "pelvis", "b_Root_00": "pelvis", "b_Hip_01": "pelvis", "b_Spine01_02": "spine",
    "b_Spine02_03": "chest", "b_Neck_04": "neck", "b_Head_05": "head",
    "b_Tail01_012": "tail", "b_Tail02_013": "tail", "b_Tail03_014": "tail",
    "b_LeftUpperArm_09": "front_left_upper_leg", "b_LeftForeArm_010": "front_left_lower_leg",
    "b_LeftHand_011": "front_left_foot", "b_RightUpperArm_06": "front_right_upper_leg",
    "b_RightForeArm_07": "front_right_lower_leg", "b_RightHand_08": "front_right_foot",
    "b_LeftLeg01_015": "back_left_upper_leg", "b_LeftLeg02_016": "back_left_lower_leg",
    "b_LeftFoot01_017": "back_left_foot", "b_LeftFoot02_018": "back_left_foot",
    "b_RightLeg01_019": "back_right_upper_leg", "b_RightLeg02_020": "back_right_lower_leg",
    "b_RightFoot01_021": "back_right_foot", "b_RightFoot02_022": "back_right_foot",
}


def rig_bone_to_part(names, parents, table=OTHER_RIG_BONE_TO_PART) -> dict:
    """A part for every bone of a rig: its own entry in ``table``, else its nearest listed
    ancestor's, else the pelvis (roots and IK helpers)."""
    out = {}
    for j, name in enumerate(names):
        k = j
        while k >= 0 and names[k] not in table:
            k = int(parents[k])
        out[name] = table[names[k]] if k >= 0 else "pelvis"
    return out


def bone_part_matrix(bone_names, bone_to_part=CMU_BONE_TO_PART, part_names=PART_NAMES) -> np.ndarray:
    """(J, K) 0/1 matrix sending each bone to its part (one of ``part_names``: the human parts, or
    a category's own, e.g. :data:`QUADRUPED_PART_NAMES`); unknown bones raise with
    their names."""
    missing = [b for b in bone_names if b not in bone_to_part]
    if missing:
        raise KeyError(f"no part for bones: {', '.join(missing)}")
    matrix = np.zeros((len(bone_names), len(part_names)), dtype=np.float32)
    for j, bone in enumerate(bone_names):
        matrix[j, part_names.index(bone_to_part[bone])] = 1
    return matrix


def parts_from_weights(skin_weights: np.ndarray, bone_names, bone_to_part=CMU_BONE_TO_PART, part_names=PART_NAMES):
    """GT part per vertex: argmax over the skin weights merged into the parts."""
    merged = np.asarray(skin_weights, np.float32) @ bone_part_matrix(bone_names, bone_to_part, part_names)
    return merged.argmax(axis=1).astype(np.int64)


#: How much chance a part bone heat gives none keeps in :func:`parts_with_bones`' product: the
#: skeleton's parts narrow the decoder's, they do not veto them (session 31's ``product`` of
#: ``benchmarks/carried_parts.py``).
BONE_PART_FLOOR = 0.05


#: Below this share of the vertices on which the decoder's most likely part and the fitted skeleton's
#: agree (read where :data:`BONE_TRUST_ON` says), :func:`parts_trusting_bones` takes the decoder to have
#: misread the character and keeps the skeleton's parts alone. Round 4 (session 34, 12 characters a
#: validation pool with A-posed copies, ``benchmarks/carried_parts.py --sources --bones --aposed``) chose
#: 0.6 on the whole mesh; round 5 (session 35, the whole pools, 40 a pool, ``--arms``,
#: ``carried_parts_sources_arms.json``) found that costing T-posed game-like characters with a long
#: breastplate 30-37 points (game-like -4.6 at its interval's lower end) and chose 0.5 on the arms.
BONE_TRUST_BELOW = 0.5
#: Where :func:`parts_trusting_bones` reads the agreement: "mesh" (every vertex, round 4's) or "arms"
#: (the vertices the skeleton puts in a shoulder, an arm or a hand; round 5 of
#: ``benchmarks/carried_parts.py``). The decoder's known failure is on the arms (an A-posed character read
#: as a T-posed body, the arms as chest); the skeleton's is a large piece over the torso and hips (a long
#: breastplate, a cape) that bone heat hands to the legs where GT keeps it on the chest.
BONE_TRUST_ON = "arms"
TRUST_REGIONS = ("mesh", "arms")
ARM_PARTS = [k for k, name in enumerate(PART_NAMES) if name.split("_", 1)[-1] in
             ("shoulder", "upper_arm", "lower_arm", "hand")]


def parts_trusting_bones(decoder_probabilities, heat_weights, bone_names, below: float = BONE_TRUST_BELOW,
                         on: str = BONE_TRUST_ON):
    """``(parts (N,), trusted)``: the decoder's most likely parts, unless they agree with the fitted
    skeleton's (bone heat's weights (N, J) merged by bone name) on fewer than a share ``below`` of the
    vertices (``on="arms"``: of those the skeleton puts in the arms; none there: the decoder's kept);
    then the skeleton's, and ``trusted`` is True. A decoder that fitted a character into a
    wrong basin (an A-posed one read as a T-posed body: arms as chest) is sure of itself vertex by
    vertex, so its probabilities do not flag it; the bones disagreeing with it does."""
    if on not in TRUST_REGIONS:
        raise ValueError(f"on must be one of {TRUST_REGIONS}, got {on!r}")
    mine = np.asarray(decoder_probabilities).argmax(1).astype(np.int64)
    bones = parts_from_weights(heat_weights, bone_names)
    read = np.isin(bones, ARM_PARTS) if on == "arms" else np.ones(len(bones), bool)
    trusted = bool(read.any() and (mine == bones)[read].mean() < below)
    return (bones if trusted else mine), trusted


def parts_with_bones(decoder_probabilities, heat_weights, bone_names, floor: float = BONE_PART_FLOOR):
    """The part per vertex (N,) most likely under both the shape decoder's part probabilities (N, K)
    and the fitted skeleton's: bone heat's skin weights (N, J) on it
    (:func:`zpt_lib.joint_fit.heat_weights`) merged into the parts by bone name, plus ``floor``.
    The decoder tells a helmet from a head where the bones cannot; the bones tell a forearm from an
    upper arm on a shape the decoder has never seen (``benchmarks/carried_parts.py --sources --bones``)."""
    bones = np.asarray(heat_weights, np.float32) @ bone_part_matrix(bone_names)
    return (np.asarray(decoder_probabilities) * (bones + floor)).argmax(1).astype(np.int64)
