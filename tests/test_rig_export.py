"""zpt rig: the character as a skinned glTF (zpt_lib.rig_export, zpt_lib.pipeline.rig)."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from zpt_lib import rig_export as X
from zpt_lib.config import REPO_ROOT

VALIDATOR = REPO_ROOT / "tools" / "gltf_validator"


@pytest.fixture(scope="module")
def knight_rig(realdata):
    """The Knight with its rig removed, rigged by us with its own walk (a few frames), TTT on."""
    from zpt_lib import retarget as R
    from zpt_lib.io import load_character, read_gltf
    from zpt_lib.pipeline import load_models, prepare, rig

    path = realdata / "quaternius" / "KnightCharacter.glb"
    character = load_character(path)
    models = load_models()
    source = read_gltf(path)
    codes, _ = R.code_from_motion(models.prior, R.motion_from_gltf(source, "HumanArmature|Walking",
                                                                   times=np.linspace(0, 0.9, 6)))
    return character, rig(prepare(character, models), {"walk": codes}, models, progress=False)


def test_weights_are_four_per_vertex_and_sum_to_one(knight_rig):
    _, result = knight_rig
    assert ((result.weights > 0).sum(1) <= X.MAX_INFLUENCES).all()
    assert np.allclose(result.weights.sum(1), 1.0, atol=1e-5)
    assert result.joints.shape == (31, 3) and result.clips["walk"].shape == (6, 31, 3, 3)


def test_the_rig_is_in_the_files_units_and_place(knight_rig):
    character, result = knight_rig
    assert np.allclose(result.vertices, character.vertices_in_file_frame(), atol=1e-4)  # a Y-up file: its own frame
    lo, hi = result.vertices.min(0), result.vertices.max(0)
    assert ((result.joints > lo - 1e-3) & (result.joints < hi + 1e-3)).all()  # joints inside the body's box


def test_round_trip_through_our_loader_and_trimesh(knight_rig, tmp_path):
    import trimesh

    from zpt_lib.io import read_gltf

    _, result = knight_rig
    path = X.save_rigged_glb(tmp_path / "knight_rigged.glb", result)
    back = read_gltf(path)
    assert back.joint_names == result.names and list(back.clips) == ["walk"]
    assert np.allclose(back.rest_vertices(), result.vertices, atol=1e-5)
    size = np.ptp(result.vertices, axis=0).max()
    for frame in (0, 3, 5):  # the file's animation, played by our glTF reader, is the rig posed by LBS
        ours = result.pose(result.clips["walk"][frame])[0]
        assert np.abs(back.posed_vertices("walk", frame / result.fps) - ours).max() < 1e-4 * size
    mesh = trimesh.load(path, force="mesh", process=False)
    assert len(mesh.vertices) == len(result.vertices) and len(mesh.faces) == len(result.faces)


def _validator_command():
    node = shutil.which("node")
    if node is None or not (VALIDATOR / "node_modules" / "gltf-validator").is_dir():
        if os.environ.get("CI"):
            pytest.fail("the Khronos glTF validator is not installed: `make tools` installs it (npm ci in "
                        "tools/gltf_validator)")
        pytest.skip("the Khronos glTF validator is not installed (make tools)")
    return [node, str(VALIDATOR / "validate.mjs")]


def test_the_khronos_validator_finds_no_errors(knight_rig, tmp_path):
    _, result = knight_rig
    path = X.save_rigged_glb(tmp_path / "knight_rigged.glb", result)
    done = subprocess.run([*_validator_command(), str(path)], capture_output=True, text=True)
    report = json.loads(done.stdout.splitlines()[-1])
    assert done.returncode == 0 and report["numErrors"] == 0, report["messages"]
    assert report["numWarnings"] == 0, report["messages"]


def test_the_validator_does_catch_a_broken_file(tmp_path):
    """The check can fail: weights that do not sum to one are an error to the validator."""
    rig = X.Rig(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), np.array([[0, 1, 2]]),
                np.zeros((2, 3), np.float32), np.array([-1, 0]), ["a", "b"],
                np.array([[0.5, 0.0], [1.0, 0.0], [0.2, 0.2]], np.float32))
    path = X.save_rigged_glb(tmp_path / "bad.glb", rig)
    # save_rigged_glb renormalises; break the stored weights by hand
    data = bytearray(path.read_bytes())
    import pygltflib as g

    gltf = g.GLTF2().load_binary(str(path))
    acc = gltf.accessors[gltf.meshes[0].primitives[0].attributes.WEIGHTS_0]
    view = gltf.bufferViews[acc.bufferView]
    blob = gltf.binary_blob()
    start = len(data) - len(blob) + view.byteOffset
    data[start:start + 4] = np.float32(3.0).tobytes()
    path.write_bytes(bytes(data))
    done = subprocess.run([*_validator_command(), str(path)], capture_output=True, text=True)
    assert done.returncode == 1 and json.loads(done.stdout.splitlines()[-1])["numErrors"] > 0


def test_an_exported_rig_is_a_pose_source_again(tmp_path):
    """A rig written with Mixamo names (a generated character's own joints and weights, a generated
    clip) is read back by our retargeting as a complete skeleton, its clip within a few degrees."""
    from data_gen import stylized
    from data_gen.poses import clip_seeds, euler_to_rotmat, make_clip
    from zpt_lib import retarget as R
    from zpt_lib.io import read_gltf
    from zpt_lib.pipeline import load_models

    character = stylized.make_stylized(stylized.sample_recipe(stylized.pool_seeds("train", 1)[0], "train"))
    clip = make_clip("walk", clip_seeds("validation", 1)[0], n_frames=8)
    rig = X.Rig(character.vertices, character.faces, character.joints, np.asarray(character.joint_parents),
                X.bone_names(character.joint_names, "mixamo"), X.keep_largest(character.skin_weights),
                {"walk": euler_to_rotmat(clip.euler).numpy()})
    assert "mixamorig:Hips" in rig.names and "mixamorig:LeftForeArm" in rig.names
    path = X.save_rigged_glb(tmp_path / "mixamo.glb", rig)
    prior = load_models().prior
    codes, target = R.code_from_motion(prior, R.motion_from_gltf(read_gltf(path), "walk"))
    assert target.missing == [] and target.convention == "mixamo"
    assert R.direction_error_degrees(prior, codes, target.bones, target.directions).mean() < 5.0


def test_keep_largest_keeps_the_four_largest():
    w = np.array([[0.05, 0.3, 0.1, 0.2, 0.25, 0.1]])
    out = X.keep_largest(w)
    assert (out[0] > 0).sum() == 4 and out[0, 0] == 0 and np.isclose(out.sum(), 1.0)
    assert np.allclose(out[0, [1, 3, 4]] / out[0, 1], w[0, [1, 3, 4]] / w[0, 1])


def _chain(joints: int = 6):
    """A straight chain of joints along x, its parents, and random poses (P, J, 3, 3) of it."""
    from scipy.spatial.transform import Rotation

    positions = np.stack([np.arange(joints) * 0.2, np.zeros(joints), np.zeros(joints)], 1)
    parents = np.arange(joints) - 1
    poses = Rotation.from_rotvec(np.random.default_rng(1).normal(0, 0.5, (8 * joints, 3))).as_matrix()
    return positions, parents, poses.reshape(8, joints, 3, 3)


def test_refitted_influences_move_vertices_as_all_their_weights_do():
    joints, parents, poses = _chain()
    rng = np.random.default_rng(0)
    vertices = rng.uniform((0, -0.1, -0.1), (1.0, 0.1, 0.1), (50, 3))
    weights = rng.dirichlet(np.ones(6), 50)  # every vertex on all six joints: the cut drops a lot
    weights[0] = [0, 0, 1, 0, 0, 0]  # a rigidly bound vertex: nothing to cut
    fitted = X.fitted_influences(weights, vertices, joints, parents, poses)
    cut = X.keep_largest(weights)
    assert ((fitted > 0).sum(1) <= 4).all() and (fitted >= 0).all() and np.allclose(fitted.sum(1), 1, atol=1e-6)
    assert ((fitted > 0) <= (cut > 0)).all()  # the same joints as the cut (or fewer)
    assert np.array_equal(fitted[0], cut[0])

    def posed(w):
        return X.Rig(vertices, np.zeros((0, 3), int), joints, parents, list("abcdef"), w).pose(poses)

    full = posed(weights)
    error = {name: np.linalg.norm(posed(w) - full, axis=-1).mean(0) for name, w in (("cut", cut), ("fitted", fitted))}
    assert error["fitted"].mean() < 0.85 * error["cut"].mean()  # 0.75 x: two of six joints cannot be made up fully
    assert (error["fitted"] <= error["cut"] + 1e-6).mean() > 0.9  # nearly every vertex closer (the ridge aside)


def test_the_rig_rejects_an_unknown_influences_choice():
    with pytest.raises(ValueError, match="influences"):
        X.character_rig(None, None, None, influences="eight")


def test_a_separate_piece_in_one_part_is_bound_rigidly():
    import trimesh

    body = trimesh.creation.box((1, 2, 1))
    hat = trimesh.creation.box((0.5, 0.2, 0.5))
    hat.apply_translation((0, 1.3, 0))
    vertices = np.vstack([body.vertices, hat.vertices])
    faces = np.vstack([body.faces, hat.faces + len(body.vertices)])
    pieces = X.mesh_pieces(vertices, faces)
    assert len(set(pieces[:len(body.vertices)])) == 1 and len(set(pieces)) == 2
    rng = np.random.default_rng(0)
    weights = rng.dirichlet(np.ones(3), len(vertices))
    weights[len(body.vertices):, 2] += 2.0  # the hat mostly follows joint 2
    parts = np.zeros(len(vertices), int)
    out, bound = X.bind_rigid_pieces(weights / weights.sum(1, keepdims=True), pieces, parts)
    assert bound == 1
    assert (out[len(body.vertices):, 2] == 1.0).all() and np.allclose(out[:len(body.vertices)],
                                                                      (weights / weights.sum(1, keepdims=True))[:len(body.vertices)])


def test_a_flat_shaded_mesh_is_one_piece():
    import trimesh

    box = trimesh.creation.box()
    split = box.vertices[box.faces].reshape(-1, 3)  # every face its own three vertices
    faces = np.arange(len(split)).reshape(-1, 3)
    assert len(set(X.mesh_pieces(split, faces))) == 1


def test_a_z_up_character_is_rigged_y_up(realdata, tmp_path):
    """glTF is Y-up: a Z-up OBJ's rig stands along y, in the file's units."""
    from zpt_lib.io import load_character, save_mesh
    from zpt_lib.pipeline import load_models, prepare, rig

    knight = load_character(realdata / "quaternius" / "KnightCharacter.glb")
    y_to_z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    path = save_mesh(tmp_path / "knight_z_up.obj", knight.vertices_in_file_frame() @ y_to_z.T, knight.faces)
    z_up = load_character(path)
    assert z_up.meta["up"]["axis"] == "z"
    result = rig(prepare(z_up, load_models()), ttt=False, progress=False)
    extent = np.ptp(result.vertices, axis=0)
    assert np.argmax(extent) == 1 and np.isclose(extent[1], np.ptp(knight.vertices_in_file_frame()[:, 1]), rtol=1e-4)


def test_zpt_rig_writes_a_file_and_refuses_bad_input(realdata, tmp_path, capsys):
    from zpt_lib.cli import main

    out = tmp_path / "rigged.glb"
    assert main(["rig", str(realdata / "quaternius" / "KnightCharacter.glb"), "-o", str(out), "--no-ttt"]) == 0
    assert out.is_file() and "31 joints" in capsys.readouterr().out
    eight = tmp_path / "rigged8.glb"  # a second set of joints and weights, for engines that read it
    assert main(["rig", str(realdata / "quaternius" / "KnightCharacter.glb"), "-o", str(eight), "--no-ttt",
                 "--joints-per-vertex", "8"]) == 0
    assert "up to 8 a vertex" in capsys.readouterr().out and eight.stat().st_size > out.stat().st_size
    assert main(["rig", str(tmp_path / "missing.obj"), "-o", str(tmp_path / "x.glb")]) == 3
    assert "missing.obj" in capsys.readouterr().err and not (tmp_path / "x.glb").exists()
    assert main(["rig", str(realdata / "quaternius" / "KnightCharacter.glb"), "-o", str(tmp_path / "x.obj")]) == 2
    bad_clip = tmp_path / "clip.txt"
    bad_clip.write_text("not a clip")
    assert main(["rig", str(realdata / "quaternius" / "KnightCharacter.glb"), "-o", str(tmp_path / "y.glb"),
                 "--pose-from", str(bad_clip)]) == 3
    assert "clip.txt" in capsys.readouterr().err and not (tmp_path / "y.glb").exists()
    witch = realdata / "quaternius" / "Witch_female.glb"  # rigged, but no animation
    assert main(["rig", str(realdata / "quaternius" / "KnightCharacter.glb"), "-o", str(tmp_path / "z.glb"),
                 "--pose-from", str(witch)]) == 3
    assert "no animation clips" in capsys.readouterr().err and not (tmp_path / "z.glb").exists()


def test_eight_joints_a_vertex_are_written_as_a_second_set(tmp_path):
    """``joints_per_vertex=8``: JOINTS_1 / WEIGHTS_1 beside JOINTS_0 / WEIGHTS_0; the validator finds no
    error, and the file played by our reader is the rig posed by LBS with all 8. More than 8 joints on a
    vertex is refused with the file's name, and nothing is written."""
    import pygltflib as g

    from data_gen import stylized
    from data_gen.poses import clip_seeds, euler_to_rotmat, make_clip
    from zpt_lib.io import read_gltf

    character = stylized.make_stylized(stylized.sample_recipe(stylized.pool_seeds("train", 1)[0], "train"))
    eight = X.keep_largest(character.skin_weights, 8)
    assert (eight > 0).sum(1).max() > 4  # some vertex needs the second set
    clip = euler_to_rotmat(make_clip("walk", clip_seeds("validation", 1)[0], n_frames=4).euler).numpy()
    rig = X.Rig(character.vertices, character.faces, character.joints, np.asarray(character.joint_parents),
                list(character.joint_names), eight, {"walk": clip})
    path = X.save_rigged_glb(tmp_path / "eight.glb", rig)
    attributes = g.GLTF2().load_binary(str(path)).meshes[0].primitives[0].attributes
    assert getattr(attributes, "JOINTS_1", None) is not None and getattr(attributes, "WEIGHTS_1", None) is not None
    done = subprocess.run([*_validator_command(), str(path)], capture_output=True, text=True)
    report = json.loads(done.stdout.splitlines()[-1])
    assert done.returncode == 0 and report["numErrors"] == 0, report["messages"]
    back, size = read_gltf(path), np.ptp(rig.vertices, axis=0).max()
    for frame in (0, 3):
        assert np.abs(back.posed_vertices("walk", frame / rig.fps) - rig.pose(clip[frame])[0]).max() < 1e-4 * size
    four = X.save_rigged_glb(tmp_path / "four.glb", X.Rig(rig.vertices, rig.faces, rig.joints, rig.parents,
                                                          rig.names, X.keep_largest(character.skin_weights)))
    assert getattr(g.GLTF2().load_binary(str(four)).meshes[0].primitives[0].attributes, "JOINTS_1", None) is None
    dense = np.full((len(rig.vertices), len(rig.joints)), 1.0 / len(rig.joints), np.float32)
    with pytest.raises(ValueError, match="dense.glb.*at most 8"):
        X.save_rigged_glb(tmp_path / "dense.glb", X.Rig(rig.vertices, rig.faces, rig.joints, rig.parents, rig.names, dense))
    assert not (tmp_path / "dense.glb").exists()
    with pytest.raises(ValueError, match="joints_per_vertex must be one of"):
        X.character_rig(None, None, None, joints_per_vertex=6)
