"""Poses from real sources (design section 3): a pose code from joint rotations, joint positions,
a BVH frame, a glTF animation frame of a rigged file, or a posed body mesh.

Another skeleton differs from ours in three ways, each handled here:

* **names**: one table per convention maps its joint names to ours (Anny's ``cmu_mb``; the
  3ds-Max-friendly CMU BVH spelling ``LeftHip``/``LeftKnee``; Mixamo ``mixamorig:*``; Quaternius
  ``UpperArm.L``; the Khronos CesiumMan sample). The table that matches most names wins; a file
  whose core joints cannot be mapped gets an error listing the names it could not map.
* **frame**: its up and forward axes; we read them from its rest skeleton (hips left-right and
  hips-to-head), so a Z-up or a turned character works too.

Quadrupeds go through the same code with their own tables (:data:`QUADRUPED_SKELETON`: the
Quaternius animals' ``FrontUpperLeg.L``, the Khronos Fox's ``b_LeftUpperArm_09``): what differs
between categories (the tables, the core joints, the bone chains, which axis the rest skeleton
gives: a standing human's spine is up, an animal's is forward) is one :class:`RetargetSkeleton`;
the skeleton of our joint names picks it (:func:`skeleton_for`).
* **rest pose**: A-pose or T-pose, bone roll. We never copy local rotations across skeletons:
  each mapped bone's *world rotation change from its own rest pose* is taken, applied to our bone
  after turning our rest bone onto the source's rest bone direction.

The rotations are then encoded by the prior and the code refined through the prior's decoder and
forward kinematics so that our bone directions match the source's (the paper fits its target
poses through VPoser the same way).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from zpt_lib.errors import ZptError
from zpt_lib.parts import QUADRUPED_LEGS, sided_legs
from zpt_lib.rigmap import snap_to_axis
from zpt_lib.skeleton import rotation_between

_SIDES = (("Left", "L", "l"), ("Right", "R", "r"))


def _sided(table_left: dict) -> dict:
    """Expand ``{source: ours}`` written with ``{S}``/``{s}``/``{side}`` placeholders to both sides."""
    out = {}
    for src, ours in table_left.items():
        for side, s, low in _SIDES:
            out[src.format(side=side, S=s, s=low)] = ours.format(side=side, S=s, s=low)
    return out


#: convention -> {source joint name: our (Anny cmu_mb) joint name}
JOINT_NAME_TABLES = {
    "cmu_mb": _sided({
        "Hips": "Hips", "LowerBack": "LowerBack", "Spine": "Spine", "Spine1": "Spine1", "Neck": "Neck",
        "Neck1": "Neck1", "Head": "Head", "{S}HipJoint": "{S}HipJoint", "{side}UpLeg": "{side}UpLeg",
        "{side}Leg": "{side}Leg", "{side}Foot": "{side}Foot", "{side}ToeBase": "{side}ToeBase",
        "{side}Shoulder": "{side}Shoulder", "{side}Arm": "{side}Arm", "{side}ForeArm": "{side}ForeArm",
        "{side}Hand": "{side}Hand", "{S}Thumb": "{S}Thumb", "{side}FingerBase": "{side}FingerBase",
        "{side}HandFinger1": "{side}HandFinger1"}),
    # the CMU BVH files as converted for 3ds Max / MotionBuilder (cgspeed): other names, same bones
    "cmu_bvh": _sided({
        "Hips": "Hips", "lowerback": "LowerBack", "Chest": "Spine", "Chest2": "Spine1", "lowerneck": "Neck",
        "Neck": "Neck1", "Head": "Head", "{S}HipJoint": "{S}HipJoint", "{side}Hip": "{side}UpLeg",
        "{side}Knee": "{side}Leg", "{side}Ankle": "{side}Foot", "{side}Toe": "{side}ToeBase",
        "{side}Collar": "{side}Shoulder", "{side}Shoulder": "{side}Arm", "{side}Elbow": "{side}ForeArm",
        "{side}Wrist": "{side}Hand", "{s}hand": "{side}FingerBase", "{S}Fingers": "{side}HandFinger1",
        "{S}Thumb": "{S}Thumb"}),
    "mixamo": _sided({
        "Hips": "Hips", "Spine": "LowerBack", "Spine1": "Spine", "Spine2": "Spine1", "Neck": "Neck",
        "Head": "Head", "{side}UpLeg": "{side}UpLeg", "{side}Leg": "{side}Leg", "{side}Foot": "{side}Foot",
        "{side}ToeBase": "{side}ToeBase", "{side}Shoulder": "{side}Shoulder", "{side}Arm": "{side}Arm",
        "{side}ForeArm": "{side}ForeArm", "{side}Hand": "{side}Hand"}),
    "quaternius": _sided({
        "Hips": "Hips", "Abdomen": "LowerBack", "Torso": "Spine", "Chest": "Spine1", "Neck": "Neck",
        "Head": "Head", "UpperLeg.{S}": "{side}UpLeg", "LowerLeg.{S}": "{side}Leg", "Foot.{S}": "{side}Foot",
        "Shoulder.{S}": "{side}Shoulder", "UpperArm.{S}": "{side}Arm", "LowerArm.{S}": "{side}ForeArm",
        "Hand.{S}": "{side}Hand", "Palm.{S}": "{side}Hand"}),
    "khronos_cesium_man": {
        "Skeleton_torso_joint_1": "Hips", "Skeleton_torso_joint_2": "Spine", "torso_joint_3": "Spine1",
        "Skeleton_neck_joint_1": "Neck", "Skeleton_neck_joint_2": "Head",
        "Skeleton_arm_joint_L__4_": "LeftArm", "Skeleton_arm_joint_L__3_": "LeftForeArm",
        "Skeleton_arm_joint_L__2_": "LeftHand", "Skeleton_arm_joint_R": "RightArm",
        "Skeleton_arm_joint_R__2_": "RightForeArm", "Skeleton_arm_joint_R__3_": "RightHand",
        "leg_joint_L_1": "LeftUpLeg", "leg_joint_L_2": "LeftLeg", "leg_joint_L_3": "LeftFoot",
        "leg_joint_L_5": "LeftToeBase", "leg_joint_R_1": "RightUpLeg", "leg_joint_R_2": "RightLeg",
        "leg_joint_R_3": "RightFoot", "leg_joint_R_5": "RightToeBase"},
}

#: Joints every source must provide: without them a pose says too little about a body.
CORE_JOINTS = ["Hips", "Head", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg", "LeftArm", "LeftForeArm",
               "RightArm", "RightForeArm"]

#: For each of our joints, the child that sets its bone direction (the next joint down the chain).
PRIMARY_CHILD = {
    "Hips": "LowerBack", "LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Neck", "Neck": "Neck1",
    "Neck1": "Head", **_sided({
        "{S}HipJoint": "{side}UpLeg", "{side}UpLeg": "{side}Leg", "{side}Leg": "{side}Foot",
        "{side}Foot": "{side}ToeBase", "{side}Shoulder": "{side}Arm", "{side}Arm": "{side}ForeArm",
        "{side}ForeArm": "{side}Hand", "{side}Hand": "{side}HandFinger1"}),
}

#: Joints whose rest direction is a pose convention (A-pose or T-pose limbs): our bone is first
#: turned onto the source's rest direction. Elsewhere (spine, neck, collars, hip joints, hands and
#: feet) rest directions differ by anatomy: the joint keeps its rest relation to its parent and
#: only the source's rotation away from its own rest is applied.
LIMB_JOINTS = {n for side in ("Left", "Right") for n in (f"{side}UpLeg", f"{side}Leg", f"{side}Arm", f"{side}ForeArm")}
LEG_JOINTS = {n for n in LIMB_JOINTS if "Leg" in n}

#: A resting leg further than this from straight down is anatomy, not a pose (a mech's or a
#: spider's splayed legs; a person's widest stance is about 20 degrees): its rest maps onto our rest.
LEG_REST_POSE_DEGREES = 30.0


def rest_is_a_pose(joint: str, source_rest_direction) -> bool:
    """Whether a limb's rest direction in the source is a pose to copy (T or A arms, a stance) rather
    than the shape of the creature; ``source_rest_direction`` in our frame (y up)."""
    if joint not in LEG_JOINTS:
        return True
    d = np.asarray(source_rest_direction, float)
    down = np.degrees(np.arccos(np.clip(-d[1] / (np.linalg.norm(d) + 1e-12), -1.0, 1.0)))
    return down <= LEG_REST_POSE_DEGREES

_PREFIXES = ("mixamorig:", "mixamorig_", "mixamorig1:", "mixamorig2:")


@dataclass(frozen=True)
class RetargetSkeleton:
    """What retargeting needs to know of one of our skeletons (a category)."""

    tables: dict  # convention -> {source joint name: our joint name}
    core: list  # joints every source must provide
    primary_child: dict  # our joint -> the child that sets its bone direction
    limb_joints: frozenset  # joints whose rest direction is a pose convention (turned onto the source's)
    left_pair: tuple  # (our left, our right) joint: their difference is the left axis
    axis_pair: tuple  # (from, to) joints whose difference gives ``axis`` at rest
    axis: str  # "up" (a standing human's hips to head) or "forward" (an animal's pelvis to chest)


HUMAN_SKELETON = RetargetSkeleton(JOINT_NAME_TABLES, CORE_JOINTS, PRIMARY_CHILD, frozenset(LIMB_JOINTS),
                                  ("LeftUpLeg", "RightUpLeg"), ("Hips", "Head"), "up")

#: Our quadruped skeleton (data_gen.quadrupeds). The rigs' extra bones (Quaternius' second and
#: third tail joints, ears, IK targets; the Fox's toes) are left out: their motion reaches ours
#: through the mapped joints around them.
QUADRUPED_SKELETON = RetargetSkeleton(
    tables={
        # Quaternius animals (Husky, Wolf, ...): "Back" is the hips, "Torso2" carries the front
        # legs. "FrontShoulder" is a sideways collar bone; below it the front leg has two bones,
        # the second down to the ground (our lower leg and foot: the foot follows the lower leg)
        "quaternius_animal": {
            "Back": "pelvis", "Torso": "spine", "Torso2": "chest", "Neck1": "neck", "Head": "head",
            "Tail1": "tail1", "Tail3": "tail2", "Tail5": "tail3",
            **sided_legs({"FrontUpperLeg.{S}": "front_{side}_upper", "FrontLowerLeg.{S}": "front_{side}_lower",
                          "BackLeg.{S}": "back_{side}_upper", "BackUpperLeg.{S}": "back_{side}_lower",
                          "BackLowerLeg.{S}": "back_{side}_foot"})},
        "khronos_fox": {
            "b_Hip_01": "pelvis", "b_Spine01_02": "spine", "b_Spine02_03": "chest", "b_Neck_04": "neck",
            "b_Head_05": "head", "b_Tail01_012": "tail1", "b_Tail02_013": "tail2", "b_Tail03_014": "tail3",
            "b_LeftUpperArm_09": "front_left_upper", "b_LeftForeArm_010": "front_left_lower",
            "b_LeftHand_011": "front_left_foot", "b_RightUpperArm_06": "front_right_upper",
            "b_RightForeArm_07": "front_right_lower", "b_RightHand_08": "front_right_foot",
            "b_LeftLeg01_015": "back_left_upper", "b_LeftLeg02_016": "back_left_lower",
            "b_LeftFoot01_017": "back_left_foot", "b_RightLeg01_019": "back_right_upper",
            "b_RightLeg02_020": "back_right_lower", "b_RightFoot01_021": "back_right_foot"},
    },
    core=["pelvis", "chest", "head", *[f"{leg}_{seg}" for leg in QUADRUPED_LEGS for seg in ("upper", "lower")]],
    primary_child={"pelvis": "spine", "spine": "chest", "chest": "neck", "neck": "head", "tail1": "tail2",
                   "tail2": "tail3", **{f"{leg}_{a}": f"{leg}_{b}" for leg in QUADRUPED_LEGS
                                        for a, b in (("upper", "lower"), ("lower", "foot"))}},
    # no pose convention to undo: every animal rests standing, and where its legs slant at rest is
    # its anatomy, so a source at rest gives our animal its rest (as copying rotations by name does)
    limb_joints=frozenset(),
    left_pair=("back_left_upper", "back_right_upper"), axis_pair=("pelvis", "chest"), axis="forward")

SKELETONS = {"human": HUMAN_SKELETON, "quadruped": QUADRUPED_SKELETON}


def skeleton_for(joint_names) -> RetargetSkeleton:
    """The retargeting skeleton of our joint names (a prior's): the one whose core joints they hold."""
    names = set(joint_names)
    for skeleton in SKELETONS.values():
        if set(skeleton.core) <= names:
            return skeleton
    raise ValueError(f"no retargeting skeleton has the joints {', '.join(list(joint_names)[:6])}, ...")


class UnmappedJointsError(ZptError):
    """A skeleton whose joints cannot be matched to ours; the message lists them."""


def _strip(name: str) -> str:
    for p in _PREFIXES:
        if name.startswith(p):
            return name[len(p):]
    return name.split("|")[-1]


def _best_table(names, skeleton: RetargetSkeleton) -> tuple[str | None, dict]:
    """The naming convention that maps most of ``names``: ``(convention, {our name: source index})``."""
    stripped = [_strip(n) for n in names]
    mixamo_prefixed = any(n.startswith(_PREFIXES) for n in names)
    best, best_map = None, {}
    for convention, table in skeleton.tables.items():
        if mixamo_prefixed and convention != "mixamo":
            continue  # "mixamorig:" names are Mixamo's, whatever else they share with Anny's
        mapping = {}
        for i, n in enumerate(stripped):
            if n in table and table[n] not in mapping:
                mapping[table[n]] = i
        if len(mapping) > len(best_map):
            best, best_map = convention, mapping
    return best, best_map


def match_joints(names, source: str = "the skeleton", skeleton: RetargetSkeleton = HUMAN_SKELETON) -> tuple[str, dict]:
    """Pick the naming convention of ``names``; returns ``(convention, {our name: source index})``.

    Raises :class:`UnmappedJointsError` naming the joints it could not map when the core joints
    of ``skeleton`` (a human's hips, head, legs, arms; an animal's pelvis, chest, head, legs)
    are not all found. Names alone: :func:`map_source_joints` reads a rig by its structure.
    """
    best, best_map = _best_table(names, skeleton)
    missing = [c for c in skeleton.core if c not in best_map]
    if missing:
        unmapped = [n for i, n in enumerate(names) if i not in best_map.values()]
        raise UnmappedJointsError(
            f"{source}: cannot map its joints to the {'body' if skeleton is HUMAN_SKELETON else 'quadruped'} "
            f"skeleton (conventions tried: {', '.join(skeleton.tables)}). Missing: {', '.join(missing)}. "
            f"Joint names that matched no convention: {', '.join(unmapped) or 'none'}")
    return best, best_map


@dataclass
class SourceMotion:
    """A skeleton in its own file frame: names, world rotations and positions at rest, and per frame."""

    path: str
    names: list
    rest_rotations: np.ndarray  # (S, 3, 3)
    rest_positions: np.ndarray  # (S, 3)
    rotations: np.ndarray  # (T, S, 3, 3)
    positions: np.ndarray  # (T, S, 3)
    parents: np.ndarray | None = None  # (S,) parent index or -1; without it, joints map by name only
    deforming: np.ndarray | None = None  # (S,) bool: the joint moves vertices (a skinned file); None: unknown

    @property
    def n_frames(self) -> int:
        return len(self.rotations)


def motion_from_bvh(path, frames=None) -> SourceMotion:
    """Every frame (or the ``frames`` listed) of a BVH file; rest = all channels at zero."""
    from zpt_lib.bvh import read_bvh

    bvh = read_bvh(path)
    frames = range(bvh.n_frames) if frames is None else list(frames)
    rots, pos = zip(*(bvh.world(f) for f in frames))
    n = len(bvh.names)
    return SourceMotion(str(path), list(bvh.names), np.tile(np.eye(3), (n, 1, 1)), bvh.rest_positions(),
                        np.stack(rots), np.stack(pos), np.asarray(bvh.parents))


def _rotation_part(matrices):
    """The rotation of (…, 4, 4) world matrices, scale removed (polar decomposition by SVD)."""
    u, _, vt = np.linalg.svd(matrices[..., :3, :3])
    r = u @ vt
    return np.where(np.linalg.det(r)[..., None, None] < 0, u @ np.diag([1, 1, -1]) @ vt, r)


def motion_from_gltf(rig, clip=None, times=None) -> SourceMotion:
    """A glTF rig (``zpt_lib.io.GltfRig``): rest = its default pose; frames at ``times`` (seconds,
    default every frame at 30 fps) of ``clip`` (a name or an index; default the first clip)."""
    if not rig.clips:
        raise ZptError(f"{rig.path}: the file has no animation clips to take a pose from")
    if clip is None:
        clip = next(iter(rig.clips))
    elif isinstance(clip, int):
        names = list(rig.clips)
        if not 0 <= clip < len(names):
            raise ZptError(f"{rig.path}: clip {clip} out of range (the file has {len(names)}: {', '.join(names)})")
        clip = names[clip]
    times = rig.frame_times(clip) if times is None else np.atleast_1d(times)
    frames = np.stack([rig.node_world_matrices(clip, t)[rig.joint_nodes] for t in times])
    return motion_at_rest(rig, frames)


def motion_at_rest(rig, frames=None) -> SourceMotion:
    """A glTF rig as a :class:`SourceMotion` whose one frame is its rest pose (a rig with no clips
    can still be read for its structure and rest), or whose frames are the world matrices
    ``frames`` (T, S, 4, 4) of its joints."""
    rest = rig.node_world_matrices()[rig.joint_nodes]
    frames = rest[None] if frames is None else frames
    return SourceMotion(rig.path, rig.joint_names, _rotation_part(rest), rest[:, :3, 3],
                        _rotation_part(frames), frames[..., :3, 3], np.asarray(rig.joint_parents),
                        _deforming_joints(rig))


def _deforming_joints(rig):
    """(S,) bool: which joints carry skin weights (None for a file with no skinned vertices: then
    there is no telling a prop's bone from a limb's)."""
    skinned = np.asarray(rig.vertex_skin) >= 0
    if not skinned.any():
        return None
    return (np.asarray(rig.weights)[skinned] > 1e-3).any(axis=0)


@dataclass
class SourceMapping:
    """How a source skeleton maps onto ours."""

    mapping: dict  # our joint -> source joint index
    convention: str  # the name table that matched ("quaternius", ...), "structure" when none did
    how: str  # "names (quaternius)", "structure", "structure, names (quaternius) as hints", + "joint map"
    missing: list  # our chains the source lacks (left at their rest)
    frame: np.ndarray | None  # (3, 3) source file frame -> ours, when read from the structure
    rig: object = None  # the zpt_lib.rigmap.RigMap, when the structure was read


def load_joint_map(path) -> dict:
    """A user's joint map: a JSON object {our joint name: their joint name}."""
    import json
    from pathlib import Path

    try:
        table = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise ZptError(f"{path}: not a readable JSON joint map ({err})") from err
    if not isinstance(table, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in table.items()):
        raise ZptError(f"{path}: a joint map is a JSON object of our joint name -> their joint name")
    return table


def map_source_joints(motion: SourceMotion, skeleton: RetargetSkeleton = HUMAN_SKELETON,
                      joint_map: dict | None = None) -> SourceMapping:
    """Map a source skeleton onto ``skeleton``: by its structure (:mod:`zpt_lib.rigmap`: a human's
    pelvis, legs, spine and arms; an animal's four legs, spine, head and tail), with the name tables
    as hints; by the names alone when the structure cannot be read (or no parents are known).
    ``joint_map`` ({our: their joint name}) overrides any entry. Raises :class:`UnmappedJointsError`
    saying what was not found."""
    from zpt_lib.rigmap import StructureError, map_human_rig, map_quadruped_rig

    convention, hints = _best_table(motion.names, skeleton)
    named = f"names ({convention})" if convention else None
    result, structure_error = None, "the file gives no joint parents"
    if motion.parents is not None:
        read = map_human_rig if skeleton is HUMAN_SKELETON else map_quadruped_rig
        try:
            rig = read(motion.names, motion.parents, motion.rest_positions, hints, deforming=motion.deforming)
        except StructureError as err:
            structure_error = str(err)
        else:
            how = "structure" + (f", {named} as hints" if rig.named else "")
            result = SourceMapping(dict(rig.mapping), convention if rig.named else "structure", how,
                                   list(rig.missing), rig.frame, rig)
    if result is None:
        try:
            convention, mapping = match_joints(motion.names, motion.path, skeleton)
        except UnmappedJointsError as err:
            raise UnmappedJointsError(f"{err} By structure: {structure_error}") from None
        result = SourceMapping(mapping, convention, f"names ({convention}; the structure could not be read)", [], None)
    if joint_map:
        _override(result, motion, skeleton, joint_map)
    return result


def describe_mapping(found: SourceMapping, motion: SourceMotion, skeleton: RetargetSkeleton = HUMAN_SKELETON) -> list:
    """Lines for a person: how the joints were mapped, ours <- theirs per chain, what is missing, and
    the rest pose's kind (a human's arm angle)."""
    lines = [f"mapped by {found.how}"]
    if found.rig is not None and "joint map" not in found.how:
        lines += found.rig.describe()
    else:
        ours = list(dict.fromkeys(j for table in skeleton.tables.values() for j in table.values()))
        lines.append(", ".join(f"{j} <- {motion.names[found.mapping[j]]}" for j in ours if j in found.mapping))
    if skeleton is HUMAN_SKELETON:
        lines.append(rest_pose_kind(found, motion))
    return lines


def rest_in_our_frame(found: SourceMapping, motion: SourceMotion) -> np.ndarray:
    """The source's rest joint positions (S, 3) turned into our frame (y up, facing +z)."""
    A = found.frame if found.frame is not None else _frame_alignment(motion.rest_positions, found.mapping)
    return motion.rest_positions @ np.asarray(A).T


def below_horizontal_degrees(start, end) -> float:
    """The angle of the bone ``start -> end`` below the horizontal (90: straight down, < 0: up)."""
    d = np.asarray(end, float) - np.asarray(start, float)
    return float(np.degrees(np.arcsin(np.clip(-d[1] / (np.linalg.norm(d) + 1e-12), -1.0, 1.0))))


def rest_pose_kind(found: SourceMapping, motion: SourceMotion) -> str:
    """"T-pose", "A-pose" or "arms down", with the upper arms' mean angle below horizontal."""
    rest = rest_in_our_frame(found, motion)
    ends = [(found.mapping.get(f"{side}Arm"), found.mapping.get(f"{side}ForeArm")) for side in ("Left", "Right")]
    angles = [below_horizontal_degrees(rest[arm], rest[fore]) for arm, fore in ends if arm is not None and fore is not None]
    if not angles:
        return "rest pose: no arms to tell a T-pose from an A-pose"
    angle = float(np.mean(angles))
    kind = "T-pose" if angle < 20 else "A-pose" if angle < 65 else "arms down"
    return f"rest pose: {kind} (upper arms {angle:.0f} degrees below horizontal)"


def _override(result: SourceMapping, motion: SourceMotion, skeleton: RetargetSkeleton, joint_map: dict) -> None:
    ours = {j for table in skeleton.tables.values() for j in table.values()} | set(skeleton.primary_child)
    for our_name, their_name in joint_map.items():
        if our_name not in ours:
            raise ZptError(f"joint map: {our_name!r} is not one of our joints ({', '.join(sorted(ours))})")
        if their_name not in motion.names:
            raise ZptError(f"joint map: {motion.path} has no joint {their_name!r}")
        result.mapping[our_name] = motion.names.index(their_name)
    result.how += ", joint map"


def _frame_alignment(src_rest, mapping, skeleton: RetargetSkeleton = HUMAN_SKELETON):
    """The rotation (3, 3) taking the source's file frame to ours (x = left, y = up, z = forward),
    read from its rest skeleton: the file axis nearest to the hips' left-right direction (left)
    and the one nearest to hips-to-head (up; a human) or pelvis-to-chest (forward; an animal)."""
    def pos(j):
        return src_rest[mapping[j]]
    a, b = skeleton.axis_pair
    left_j, right_j = skeleton.left_pair
    main = snap_to_axis(pos(b) - (0.5 * (pos(left_j) + pos(right_j)) if skeleton.axis == "up" else pos(a)))
    left = snap_to_axis(pos(left_j) - pos(right_j), exclude=main)
    if skeleton.axis == "up":
        return np.stack([left, main, np.cross(left, main)])
    return np.stack([left, np.cross(main, left), main])


def _heading(R):
    """Rotation about y (3, 3) of a world rotation R: where it turns the forward axis z."""
    f = R[:, 2]
    angle = np.arctan2(f[0], f[2])
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _bone_end(mapping: dict, joint: str, skeleton: RetargetSkeleton = HUMAN_SKELETON):
    """The nearest mapped joint down ``joint``'s primary chain (None when there is none)."""
    child = skeleton.primary_child.get(joint)
    while child is not None:
        if child in mapping:
            return child
        child = skeleton.primary_child.get(child)
    return None


@dataclass
class Retargeted:
    """Our local rotations (T, J, 3, 3) for a source motion, and the bone directions they aim at."""

    rotations: np.ndarray
    bones: list  # (our joint, our end joint) pairs with a source counterpart
    directions: np.ndarray  # (T, bones, 3) unit directions in our frame, heading removed
    convention: str  # the name table that matched, or "structure"
    how: str = ""  # how the joints were mapped (SourceMapping.how)
    missing: list = field(default_factory=list)  # our chains the source lacks: left at their rest


def retarget_rotations(motion: SourceMotion, joint_names, parents, rest_joints, keep_heading: bool = False,
                       joint_map: dict | None = None) -> Retargeted:
    """Map a source motion onto our skeleton (names, parents, rest joints (J, 3) in its rest pose:
    a human's T-pose, an animal standing). Joints without a source counterpart keep their rest
    relation to their parent."""
    skeleton = skeleton_for(joint_names)
    found = map_source_joints(motion, skeleton, joint_map)
    mapping = found.mapping
    index = {n: i for i, n in enumerate(joint_names)}
    A = found.frame if found.frame is not None else _frame_alignment(motion.rest_positions, mapping, skeleton)
    T, J = motion.n_frames, len(joint_names)
    # per our joint: the world change of its source bone, expressed in our frame
    delta = np.einsum("ab,tsbc,sdc,ed->tsae", A, motion.rotations, motion.rest_rotations, A)
    src_rest = motion.rest_positions @ A.T
    world = np.zeros((T, J, 3, 3))
    corrections = np.tile(np.eye(3), (J, 1, 1))
    bones = []
    for j, name in enumerate(joint_names):
        p = parents[j]
        if p >= 0:
            corrections[j] = corrections[p]
        if name not in mapping:
            world[:, j] = world[:, p] if p >= 0 else np.eye(3)
            continue
        end = _bone_end(mapping, name, skeleton)
        if end is not None:
            ours_dir = rest_joints[index[end]] - rest_joints[j]
            src_dir = src_rest[mapping[end]] - src_rest[mapping[name]]
            if min(np.linalg.norm(ours_dir), np.linalg.norm(src_dir)) > 1e-6 * np.ptp(src_rest, 0).max():
                bones.append((name, end))
                if name in skeleton.limb_joints and rest_is_a_pose(name, src_dir):
                    corrections[j] = rotation_between(ours_dir, src_dir)
        world[:, j] = delta[:, mapping[name]] @ corrections[j]
    heading = np.stack([np.eye(3) if keep_heading else _heading(world[t, 0]) for t in range(T)])
    world = np.einsum("tba,tjbc->tjac", heading, world)  # heading^T @ world
    local = world.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            local[:, j] = np.swapaxes(world[:, p], -1, -2) @ world[:, j]
    # the directions aimed at: each bone's rest direction turned by its world rotation (for the
    # limbs, that is the source bone's own direction)
    rest_dirs = np.stack([rest_joints[index[e]] - rest_joints[index[b]] for b, e in bones])
    dirs = np.einsum("tnab,nb->tna", world[:, [index[b] for b, _ in bones]], rest_dirs)
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    return Retargeted(local.astype(np.float32), bones, dirs.astype(np.float32), found.convention, found.how,
                      found.missing)


# ---------------------------------------------------------------------------------------------
# Pose codes through the prior
# ---------------------------------------------------------------------------------------------

def _bone_index(prior, bones):
    names = prior.config.joint_names
    return [names.index(b) for b, _ in bones], [names.index(e) for _, e in bones]


def bone_directions(prior, rotations, bones, rest_joints=None):
    """Unit directions (B, bones, 3) of ``bones`` ((joint, end) pairs) posed by ``rotations``."""
    import torch

    from zpt_lib.prior import joint_positions

    pos = joint_positions(prior, torch.as_tensor(rotations, dtype=torch.float32), rest_joints)
    a, b = _bone_index(prior, bones)
    return torch.nn.functional.normalize(pos[:, b] - pos[:, a], dim=-1)


def fit_pose_code(prior, directions=None, bones=None, rotations=None, init=None, steps: int = 200, lr: float = 0.05,
                  w_rotations: float = 0.1, w_prior: float = 1e-6, rest_joints=None) -> np.ndarray:
    """Codes (B, latent) whose decoded pose points ``bones`` along ``directions`` (B, bones, 3)
    and, when given, stays near ``rotations`` (B, J, 3, 3); a short Adam loop over the codes with
    the decoder frozen, from ``init`` (default: the encoder's code of ``rotations``, else zero).

    The prior weight was chosen on the validation pool (``benchmarks/pose_code_fit.py``): the old
    1e-3 held every bone about twice as far from its target as 1e-6, and left the posed characters
    measurably further off (PMD of M); 1e-4 to 1e-6 pose them alike (no measurable difference), and
    of those 1e-6 follows the source's bones most closely."""
    import torch

    from zpt_lib.prior import encode

    if init is None:
        init = encode(prior, rotations) if rotations is not None else \
            np.zeros((len(directions), prior.config.latent_dim), np.float32)
    code = torch.nn.Parameter(torch.as_tensor(np.asarray(init, np.float32)).clone())
    target_dirs = None if directions is None else torch.as_tensor(np.asarray(directions, np.float32))
    target_rot = None if rotations is None else torch.as_tensor(np.asarray(rotations, np.float32))
    opt = torch.optim.Adam([code], lr=lr)
    for _ in range(steps):
        decoded = prior.decode(code)
        loss = w_prior * (code ** 2).sum(-1).mean()
        if target_dirs is not None:
            pos_dirs = bone_directions(prior, decoded, bones, rest_joints)
            loss = loss + ((pos_dirs - target_dirs) ** 2).sum(-1).mean()
        if target_rot is not None:
            loss = loss + w_rotations * ((decoded - target_rot) ** 2).sum((-1, -2)).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return code.detach().numpy()


def direction_error_degrees(prior, codes, bones, directions) -> np.ndarray:
    """Angles (B, bones) between the bones of the decoded codes and the target directions."""
    import torch

    with torch.no_grad():
        d = bone_directions(prior, prior.decode(torch.as_tensor(np.asarray(codes, np.float32))), bones).numpy()
    return np.degrees(np.arccos(np.clip((d * directions).sum(-1), -1.0, 1.0)))


def code_from_rotations(prior, rotations, refine_steps: int = 0, init=None) -> np.ndarray:
    """(a) Codes (B, latent) of our local rotations (B, J, 3, 3): the encoder, then optionally a
    refinement that matches every bone's direction and rotation (from ``init`` when given, else
    from the encoder's codes)."""
    from zpt_lib.prior import encode

    rotations = np.asarray(rotations, np.float32).reshape(-1, prior.n_joints, 3, 3)
    if refine_steps <= 0:
        return encode(prior, rotations)
    bones = [(prior.config.joint_names[j], prior.config.joint_names[c]) for c, j in enumerate(prior.config.parents)
             if j >= 0]
    import torch

    dirs = bone_directions(prior, torch.as_tensor(rotations), bones).numpy()
    return fit_pose_code(prior, dirs, bones, rotations=rotations, init=init, steps=refine_steps)


def code_from_joint_positions(prior, positions, names=None, steps: int = 300, w_prior: float | None = None,
                              mapping: dict | None = None) -> np.ndarray:
    """(b) Codes (B, latent) from joint positions (B, S, 3) alone, fitted through the decoder and
    forward kinematics to the bone directions :func:`bone_targets` reads off them (scale-free, so
    any body size works). ``names`` and ``mapping``: as :func:`bone_targets` takes them."""
    targets = bone_targets(prior, positions, names, mapping)
    return fit_pose_code(prior, targets.directions.astype(np.float32), targets.bones, steps=steps,
                         **({} if w_prior is None else {"w_prior": w_prior}))


@dataclass
class BoneTargets:
    """What a pose code is fitted to when a pose comes as joint positions."""

    bones: list  # (our joint, our end joint) pairs with a source counterpart
    directions: np.ndarray  # (B, bones, 3) unit directions, in our frame (x left, y up, z forward)
    frames: np.ndarray  # (B, 3, 3) per frame, the rotation from the source's frame to ours (heading removed)
    mapping: dict  # {our joint: source index}


def bone_targets(prior, positions, names=None, mapping: dict | None = None) -> BoneTargets:
    """The bone directions of joint positions (B, S, 3), in our frame.

    ``names=None`` and no ``mapping``: the positions are our joints, in our order and frame (y up,
    facing +z). Otherwise they are a source skeleton's joints, in any frame, mapped onto ours by
    ``mapping`` ({our joint: source index}, as :func:`map_source_joints` reads a rig by its
    structure) or else by their ``names``: the frame is read from the first frame's hips and head,
    and each frame's heading (where the hips face) is removed.
    """
    positions = np.asarray(positions, np.float64)
    positions = positions[None] if positions.ndim == 2 else positions
    ours = prior.config.joint_names
    skeleton = skeleton_for(ours)
    frames = np.broadcast_to(np.eye(3), (len(positions), 3, 3))
    if names is None and mapping is None:
        mapping, pos = {n: i for i, n in enumerate(ours)}, positions
    else:
        if mapping is None:
            _, mapping = match_joints(names, skeleton=skeleton)
        A = _frame_alignment(positions[0], mapping, skeleton)
        pos = positions @ A.T
        # remove each frame's heading: the turn about y that brings hips left-right back onto +x
        left = pos[:, mapping[skeleton.left_pair[0]]] - pos[:, mapping[skeleton.left_pair[1]]]
        angle = -np.arctan2(left[:, 2], left[:, 0])
        c, s = np.cos(angle), np.sin(angle)
        turn = np.zeros((len(pos), 3, 3))
        turn[:, 0, 0], turn[:, 0, 2], turn[:, 1, 1], turn[:, 2, 0], turn[:, 2, 2] = c, -s, 1, s, c
        pos = np.einsum("tab,tnb->tna", turn, pos)
        frames = turn @ A
    size = np.ptp(pos[0], 0).max()
    bones = [(j, e) for j in ours if j in mapping and (e := _bone_end(mapping, j, skeleton)) is not None
             and np.linalg.norm(pos[0, mapping[e]] - pos[0, mapping[j]]) > 1e-6 * size]
    dirs = np.stack([pos[:, mapping[e]] - pos[:, mapping[b]] for b, e in bones], 1)
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True) + 1e-12
    return BoneTargets(bones, dirs, np.asarray(frames), dict(mapping))


def code_from_motion(prior, motion: SourceMotion, refine_steps: int = 100,
                     joint_map: dict | None = None) -> tuple[np.ndarray, Retargeted]:
    """Codes (T, latent) for every frame of a source motion, and the retargeting behind them."""
    cfg = prior.config
    target = retarget_rotations(motion, cfg.joint_names, cfg.parents, np.asarray(cfg.mean_rest_joints),
                                joint_map=joint_map)
    codes = fit_pose_code(prior, target.directions, target.bones, rotations=target.rotations, steps=refine_steps) \
        if refine_steps > 0 else code_from_rotations(prior, target.rotations)
    return codes, target


def code_from_bvh(prior, path, frames=None, refine_steps: int = 100) -> np.ndarray:
    """(c) Codes (T, latent) of BVH frames (default: every frame)."""
    return code_from_motion(prior, motion_from_bvh(path, frames), refine_steps)[0]


def code_from_gltf(prior, path_or_rig, clip=None, times=None, refine_steps: int = 100) -> np.ndarray:
    """(d) Codes (T, latent) of a rigged glTF/GLB file's animation frames."""
    from zpt_lib.io import read_gltf

    rig = read_gltf(path_or_rig) if not hasattr(path_or_rig, "joint_nodes") else path_or_rig
    return code_from_motion(prior, motion_from_gltf(rig, clip, times), refine_steps)[0]


def code_from_posed_mesh(prior, body, posed_vertices, steps: int = 300, lr: float = 0.05) -> np.ndarray:
    """(e) The code (1, latent) that poses a rigged rest ``body`` (a Character with skin weights
    and joints, our skeleton) onto ``posed_vertices`` (N, 3), same vertex order; fitted by LBS
    through the decoder (vertex distance), from the zero code."""
    import torch

    from zpt_lib.skeleton import lbs

    target = torch.as_tensor(np.asarray(posed_vertices, np.float32))
    if target.shape != (body.n_vertices, 3):
        raise ValueError(f"the posed mesh has {tuple(target.shape)} vertices, the body {body.n_vertices}: "
                         "a posed body mesh must have the rest body's vertices in the same order")
    code = torch.nn.Parameter(torch.zeros(1, prior.config.latent_dim))
    opt = torch.optim.Adam([code], lr=lr)
    weights = torch.as_tensor(body.skin_weights, dtype=torch.float32)
    rest = torch.as_tensor(body.vertices, dtype=torch.float32)
    for _ in range(steps):
        verts, _ = lbs(rest, weights, prior.decode(code), body.joints.astype(np.float32), body.joint_parents)
        loss = ((verts[0] - target) ** 2).sum(-1).mean() + 1e-5 * (code ** 2).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return code.detach().numpy()
