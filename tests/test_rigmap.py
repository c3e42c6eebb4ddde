"""Skeletons mapped by structure, names as hints (zpt_lib.rigmap, zpt_lib.retarget.map_source_joints)."""

import json

import numpy as np
import pytest

from zpt_lib import retarget as R
from zpt_lib.rigmap import StructureError, is_ignored_bone, map_human_rig

MAIN = ["Hips", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot",
        "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm", "RightHand"]
HUMANOIDS = ["khronos/CesiumMan.glb", "quaternius/KnightCharacter.glb", "quaternius/Adventurer_male.glb",
             "quaternius/Witch_female.glb", "quaternius/Space_Astronaut_BarbaraTheBee.glb",
             "quaternius/Space_Astronaut_FernandoTheFlamingo.glb", "quaternius/Space_Astronaut_FinnTheFrog.glb",
             "quaternius/Space_Astronaut_RaeTheRedPanda.glb", "quaternius/Space_Enemy_Large.glb"]
ARMLESS = ["quaternius/Space_Mech_BarbaraTheBee.glb", "quaternius/Space_Mech_FinnTheFrog.glb",
           "quaternius/Cyberpunk_Enemy_2Legs.glb", "quaternius/Cyberpunk_Enemy_Large.glb"]


def _skeleton(realdata, name):
    if name.endswith(".bvh"):
        from zpt_lib.bvh import read_bvh

        bvh = read_bvh(realdata / name)
        return list(bvh.names), np.asarray(bvh.parents), bvh.rest_positions()
    from zpt_lib.io import read_gltf

    rig = read_gltf(realdata / name)
    return rig.joint_names, np.asarray(rig.joint_parents), rig.joint_positions()


@pytest.mark.parametrize("name", HUMANOIDS + ["cmu/131_01.bvh"])
def test_every_developer_humanoid_maps_by_structure(realdata, name):
    names, parents, pos = _skeleton(realdata, name)
    rig = map_human_rig(names, parents, pos)  # no name hints at all
    assert set(MAIN) <= set(rig.mapping) and rig.missing == []
    assert np.allclose(rig.up, [0, 1, 0]) and np.allclose(rig.forward, [0, 0, 1])
    left_leg, right_leg = pos[rig.mapping["LeftUpLeg"]], pos[rig.mapping["RightUpLeg"]]
    assert left_leg[0] > right_leg[0]  # the character's left is +x when it faces +z, whatever the names say


@pytest.mark.parametrize("name", ARMLESS)
def test_a_rig_without_arms_maps_and_says_so(realdata, name):
    names, parents, pos = _skeleton(realdata, name)
    rig = map_human_rig(names, parents, pos)
    assert rig.missing == ["left_arm", "right_arm"]
    assert {"Hips", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg"} <= set(rig.mapping)
    assert any("missing" in line for line in rig.describe())


@pytest.mark.parametrize("name", HUMANOIDS + ["cmu/131_01.bvh"])
def test_names_and_structure_agree_on_the_main_joints(realdata, name):
    names, parents, pos = _skeleton(realdata, name)
    _, hints = R._best_table(names, R.HUMAN_SKELETON)
    with_names, alone = map_human_rig(names, parents, pos, hints), map_human_rig(names, parents, pos)
    limbs = [j for j in MAIN if j not in ("Hips",)]
    assert {j: with_names.mapping[j] for j in limbs} == {j: alone.mapping[j] for j in limbs}
    assert with_names.named > 0


def _scrambled(names, parents, pos, seed):
    """The same skeleton with random names, shuffled order, extra non-deforming bones and a leg with
    an extra segment. Returns (names, parents, pos, where each original joint went)."""
    rng = np.random.default_rng(seed)
    names, parents, pos = list(names), list(map(int, parents)), [np.asarray(p, float) for p in pos]
    knee, ankle = names.index("LeftKnee"), names.index("LeftAnkle")
    names.append("MidShin"), parents.append(knee), pos.append(0.5 * (pos[knee] + pos[ankle]))
    parents[ankle] = len(names) - 1  # knee -> mid shin -> ankle: a digitigrade-like extra segment
    hip, root = names.index("RightHip"), names.index("Hips")
    names.append("thighTwist"), parents.append(hip), pos.append(pos[hip] + 0.3 * (pos[names.index("RightKnee")] - pos[hip]))
    names.append("IK_foot_target"), parents.append(root), pos.append(pos[ankle] + [0, 0, 3.0])
    names.append("knee_pole"), parents.append(root), pos.append(pos[knee] + [0, 0, 12.0])
    n = len(names)
    perm = rng.permutation(n)  # new index i holds old joint perm[i]
    where = np.empty(n, int)
    where[perm] = np.arange(n)
    random_names = [f"j{rng.integers(1e6)}_{i}" for i in range(n)]
    keep = {"IK_foot_target", "knee_pole"}  # the only evidence of what these two are for is their name
    new_names = [names[k] if names[k] in keep else random_names[i] for i, k in enumerate(perm)]
    new_parents = [int(where[parents[k]]) if parents[k] >= 0 else -1 for k in perm]
    return new_names, np.asarray(new_parents), np.stack([pos[k] for k in perm]), where


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_renamed_reordered_skeleton_with_extra_bones_maps_the_same(realdata, seed):
    names, parents, pos = _skeleton(realdata, "cmu/131_01.bvh")
    truth = map_human_rig(names, parents, pos).mapping
    new_names, new_parents, new_pos, where = _scrambled(names, parents, pos, seed)
    rig = map_human_rig(new_names, new_parents, new_pos)
    for joint in MAIN:
        assert rig.mapping[joint] == where[truth[joint]], joint
    ignored = {new_names[i] for i in rig.ignored}
    assert {"IK_foot_target", "knee_pole"} <= ignored


def test_a_z_up_skeleton_maps_with_z_up(realdata):
    names, parents, pos = _skeleton(realdata, "quaternius/KnightCharacter.glb")
    y_to_z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    rig, z_rig = map_human_rig(names, parents, pos), map_human_rig(names, parents, pos @ y_to_z.T)
    assert np.allclose(z_rig.up, [0, 0, 1]) and z_rig.mapping == rig.mapping


def test_no_legs_is_a_clear_error():
    names = ["root", "spine", "head", "arm_a", "arm_b"]
    pos = np.array([[0, 1.0, 0], [0, 1.2, 0], [0, 1.6, 0], [0.5, 1.3, 0], [-0.5, 1.3, 0]])
    with pytest.raises(StructureError, match="no pelvis with two legs"):
        map_human_rig(names, [-1, 0, 1, 1, 1], pos)


def test_bone_names_that_say_what_a_bone_is_for():
    for name in ["PoleTarget.L", "IK_foot", "ikHand", "PT.R", "Head_end", "mixamorig:LeftForeArmTwist", "ctrl_root"]:
        assert is_ignored_bone(name), name
    for name in ["UpperLeg.L", "Hips", "LeftHandPinky1", "Spine2", "Pelvis"]:
        assert not is_ignored_bone(name), name


def test_a_bvh_with_unknown_joint_names_is_a_pose_source(realdata, tmp_path):
    """Every joint of the CMU clip renamed: it maps by structure, and poses as well as the named file."""
    from zpt_lib.pipeline import load_models

    prior = load_models().prior
    text = (realdata / "cmu" / "131_01.bvh").read_text()
    names = R.motion_from_bvh(realdata / "cmu" / "131_01.bvh", frames=[0]).names
    for i, name in enumerate(sorted(names, key=len, reverse=True)):
        text = text.replace(f" {name}\n", f" bone{i:02d}\n")
    renamed = tmp_path / "renamed.bvh"
    renamed.write_text(text)
    frames = range(0, 994, 200)
    named_codes, named = R.code_from_motion(prior, R.motion_from_bvh(realdata / "cmu" / "131_01.bvh", frames))
    codes, target = R.code_from_motion(prior, R.motion_from_bvh(renamed, frames))
    assert target.convention == "structure" and target.how == "structure"
    err = R.direction_error_degrees(prior, codes, target.bones, target.directions).mean()
    named_err = R.direction_error_degrees(prior, named_codes, named.bones, named.directions).mean()
    assert err < named_err + 2.0


def test_an_armless_rig_leaves_our_arms_at_rest(realdata):
    from zpt_lib.io import read_gltf
    from zpt_lib.pipeline import load_models

    cfg = load_models().prior.config
    rig = read_gltf(realdata / "quaternius" / "Space_Mech_BarbaraTheBee.glb")
    motion = R.motion_from_gltf(rig, "Walk" if "Walk" in rig.clips else None, times=[0.2, 0.6])
    target = R.retarget_rotations(motion, cfg.joint_names, cfg.parents, np.asarray(cfg.mean_rest_joints))
    assert target.missing == ["left_arm", "right_arm"]
    for joint in ("LeftArm", "LeftForeArm", "RightArm", "RightForeArm"):
        assert np.allclose(target.rotations[:, cfg.joint_names.index(joint)], np.eye(3), atol=1e-5)


def test_a_joint_map_overrides_an_entry(realdata, tmp_path):
    motion = R.motion_from_bvh(realdata / "cmu" / "131_01.bvh", frames=[0])
    path = tmp_path / "map.json"
    path.write_text(json.dumps({"LeftForeArm": "LeftWrist"}))
    found = R.map_source_joints(motion, joint_map=R.load_joint_map(path))
    assert motion.names[found.mapping["LeftForeArm"]] == "LeftWrist" and found.how.endswith("joint map")
    with pytest.raises(ValueError, match="no joint 'Elbow'"):
        R.map_source_joints(motion, joint_map={"LeftForeArm": "Elbow"})
    with pytest.raises(ValueError, match="not one of our joints"):
        R.map_source_joints(motion, joint_map={"LeftElbow": "LeftWrist"})
    path.write_text("[1, 2]")
    with pytest.raises(ValueError, match="map.json"):
        R.load_joint_map(path)


@pytest.mark.parametrize("name, animal", [("khronos/Fox.glb", True), ("quaternius/Wolf.glb", True),
                                          ("quaternius/Husky.glb", True), ("quaternius/KnightCharacter.glb", False),
                                          ("khronos/CesiumMan.glb", False)])
def test_an_animal_read_as_a_human_source_is_flagged(realdata, name, animal):
    names, parents, pos = _skeleton(realdata, name)
    lines = map_human_rig(names, parents, pos).describe()
    assert any("--category quadruped" in line for line in lines) == animal


@pytest.mark.parametrize("name", ["quaternius/Husky.glb", "khronos/Fox.glb"])
def test_an_animal_rig_with_unknown_names_maps_by_structure(realdata, name):
    """Names matching no animal table: the legs, spine, head and tail are found from the joint graph."""
    from zpt_lib.io import read_gltf
    from zpt_lib.pipeline import load_models

    prior = load_models(category="quadruped").prior
    rig = read_gltf(realdata / name)
    clip = next(iter(rig.clips))
    named = R.motion_from_gltf(rig, clip, times=[0.1, 0.4, 0.7])
    # IK targets and pole vectors keep their names: the name is the only evidence of what they are for
    new_names = [n if is_ignored_bone(n) else f"bone{i}" for i, n in enumerate(named.names)]
    renamed = R.SourceMotion(named.path, new_names, named.rest_rotations,
                             named.rest_positions, named.rotations, named.positions, named.parents)
    codes, target = R.code_from_motion(prior, renamed)
    assert target.convention == "structure"
    found = R.map_source_joints(renamed, R.QUADRUPED_SKELETON)
    assert set(R.QUADRUPED_SKELETON.core) <= set(found.mapping)
    _, by_name = R.match_joints(named.names, skeleton=R.QUADRUPED_SKELETON)
    for joint in ("pelvis", "chest", "front_left_upper", "front_right_upper", "back_left_upper", "back_right_upper"):
        assert found.mapping[joint] == by_name[joint], joint  # left and right from the rest pose, not names
    err = R.direction_error_degrees(prior, codes, target.bones, target.directions).mean()
    assert err < 15.0, err


@pytest.mark.parametrize("name, seed", [("khronos/Fox.glb", 0), ("quaternius/Wolf.glb", 1)])
def test_a_renamed_reordered_animal_with_extra_bones_maps_the_same(realdata, name, seed):
    """Structure first for animals too: random names, shuffled joints, an IK target and an extra
    segment in a back leg's shin change nothing the structure found."""
    from zpt_lib.rigmap import map_quadruped_rig

    names, parents, pos = _skeleton(realdata, name)
    truth = map_quadruped_rig(names, parents, pos)
    leg = truth.chains["back_left_leg"]
    names, parents, pos = list(names), list(map(int, parents)), [np.asarray(p, float) for p in pos]
    lower, foot = truth.mapping["back_left_lower"], truth.mapping["back_left_foot"]
    names.append("extraShin"), parents.append(lower), pos.append(0.5 * (pos[lower] + pos[foot]))
    parents[foot] = len(names) - 1  # lower leg -> extra shin -> foot: a digitigrade-like extra segment
    names.append("IK_paw"), parents.append(int(np.flatnonzero(np.asarray(parents) < 0)[0])), pos.append(pos[leg[-1]] + 0.1)
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(names))
    where = np.empty(len(names), int)
    where[perm] = np.arange(len(names))
    new_names = [names[k] if names[k] == "IK_paw" else f"b{rng.integers(1e6)}_{i}" for i, k in enumerate(perm)]
    new_parents = np.asarray([int(where[parents[k]]) if parents[k] >= 0 else -1 for k in perm])
    rig = map_quadruped_rig(new_names, new_parents, np.stack([pos[k] for k in perm]))
    for joint in ("pelvis", "chest", "head", *[f"{leg}_upper" for leg in ("front_left", "front_right", "back_left", "back_right")],
                  "front_left_lower", "front_right_lower", "back_left_lower", "back_right_lower"):
        assert rig.mapping[joint] == where[truth.mapping[joint]], joint
    assert "IK_paw" in {new_names[i] for i in rig.ignored}


def test_a_weightless_prop_bone_is_not_taken_for_the_head(realdata):
    """A gun bone held above the head moves no vertex: in a skinned file it is a prop, not the head."""
    names, parents, pos = _skeleton(realdata, "quaternius/KnightCharacter.glb")
    rig = map_human_rig(names, parents, pos)
    head = rig.mapping["Head"]
    names, parents, pos = list(names) + ["Weapon"], np.append(parents, parents[head]), np.vstack([pos, pos[head] + [0, 1.0, 0]])
    assert map_human_rig(names, parents, pos).mapping["Head"] == len(names) - 1  # without weights: the highest joint
    deforming = np.ones(len(names), bool)
    deforming[-1] = False
    with_weights = map_human_rig(names, parents, pos, deforming=deforming)
    assert with_weights.mapping["Head"] == head and "Weapon" in [names[i] for i in with_weights.ignored]


def test_weightless_end_joints_are_kept():
    """A chain's own weightless tip (a head's top) still gives its parent's bone a direction."""
    from zpt_lib.rigmap import non_deforming_branches

    parents = np.array([-1, 0, 1, 0, 3, 3])  # 0 root, 1 spine, 2 spine tip; 3 chest, 4 arm, 5 prop
    deforming = np.array([True, True, False, True, True, False])
    assert non_deforming_branches(parents, deforming) == {5}


def test_our_own_skeleton_maps_onto_itself():
    """A generated character's own rig (T-pose, narrow stance, toes pointing forward) maps joint for joint
    by structure alone: feet whose toes point forward still lie on opposite sides of the hips."""
    from data_gen import stylized

    character = stylized.make_stylized(stylized.sample_recipe(stylized.pool_seeds("train", 1)[0], "train"))
    names = character.joint_names
    rig = map_human_rig([f"bone{i}" for i in range(len(names))], np.asarray(character.joint_parents), character.joints)
    assert rig.missing == []
    for joint in MAIN:
        assert names[rig.mapping[joint]] == joint, joint
