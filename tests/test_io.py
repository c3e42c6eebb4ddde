import json

import numpy as np
import pytest

from zpt_lib.character import MeshError
from zpt_lib.cli import main as zpt
from zpt_lib.io import load_character, read_gltf, read_mesh, save_mesh

BIND_POSE_FILES = ["khronos/CesiumMan.glb", "khronos/Fox.glb", "quaternius/Adventurer_male.glb",
                   "quaternius/Witch_female.glb"]
ALL_FILES = BIND_POSE_FILES + ["quaternius/KnightCharacter.glb", "quaternius/Husky.glb",
                               "quaternius/Wolf.glb", "quaternius/Cyberpunk_Enemy_2Legs.glb",
                               "quaternius/Cyberpunk_Enemy_Large.glb"] + [  # Draco-compressed:
    f"quaternius/Space_{n}.glb" for n in ("Astronaut_BarbaraTheBee", "Astronaut_FernandoTheFlamingo",
                                          "Astronaut_FinnTheFrog", "Astronaut_RaeTheRedPanda", "Enemy_Large",
                                          "Mech_BarbaraTheBee", "Mech_FinnTheFrog")]


def test_obj_round_trip_keeps_vertex_order(tmp_path, sphere):
    v, f = sphere
    perm = np.random.default_rng(0).permutation(len(v))  # an arbitrary file order
    v, f = v[perm], np.argsort(perm)[f]
    for suffix in (".obj", ".ply"):
        save_mesh(tmp_path / f"s{suffix}", v, f)
        v2, f2 = read_mesh(tmp_path / f"s{suffix}")
        assert np.allclose(v2, v, atol=1e-5) and np.array_equal(f2, f)


def test_obj_polygons_are_fanned_and_character_is_normalised(tmp_path):
    (tmp_path / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 2 0\nv 0 2 1\nvt 0 0\nf 1/1 2/1 3/1 4/1\n")
    c = load_character(tmp_path / "quad.obj")
    assert c.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert np.isclose(c.vertices[:, 1].max(), 1) and np.allclose(c.vertices_in_file_frame()[2], [1, 2, 0])


@pytest.mark.parametrize("content, message", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
    ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
    ("hello, I am not a mesh\n", "no vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "face indices"),
])
def test_bad_obj_files_raise_clear_errors(tmp_path, content, message):
    path = tmp_path / "bad.obj"
    path.write_text(content)
    with pytest.raises(MeshError, match=message) as err:
        load_character(path)
    assert "bad.obj" in str(err.value)


def test_missing_unsupported_and_non_mesh_files(tmp_path):
    with pytest.raises(MeshError, match="no such file"):
        load_character(tmp_path / "nope.obj")
    (tmp_path / "x.fbx").write_text("?")
    with pytest.raises(MeshError, match="unsupported file type"):
        load_character(tmp_path / "x.fbx")
    (tmp_path / "junk.ply").write_bytes(b"\x00\x01garbage")
    with pytest.raises(MeshError, match="junk.ply"):
        load_character(tmp_path / "junk.ply")
    (tmp_path / "junk.glb").write_bytes(b"\x00\x01garbage")
    with pytest.raises(MeshError, match="junk.glb"):
        load_character(tmp_path / "junk.glb")


def test_empty_gltf_is_a_clear_error(tmp_path):
    path = tmp_path / "empty.gltf"
    path.write_text(json.dumps({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0}))
    with pytest.raises(MeshError, match="no triangle mesh"):
        load_character(path)


def test_save_is_atomic(tmp_path, sphere):
    v, f = sphere
    with pytest.raises(MeshError):
        save_mesh(tmp_path / "out.obj", v, f[:, :2])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ALL_FILES)
def test_realdata_gltf_rest_is_skinning_at_default_pose(realdata, name):
    rig = read_gltf(realdata / name)
    c = load_character(realdata / name)
    assert c.n_vertices == len(rig.local_positions) and c.skin_weights.shape == (c.n_vertices, rig.n_joints)
    assert np.allclose(c.skin_weights.sum(1), 1, atol=1e-4)
    assert np.isclose(c.vertices[:, 1].min(), 0, atol=1e-5) and np.isclose(np.ptp(c.vertices[:, 1]), 1, atol=1e-5)
    assert np.allclose(c.transform.to_normalised(rig.posed_vertices()), c.vertices, atol=1e-5)
    assert all(p < i for i, p in enumerate(c.joint_parents))


@pytest.mark.parametrize("name", BIND_POSE_FILES)
def test_realdata_skinning_at_bind_pose_reproduces_the_stored_mesh(realdata, name):
    """Where the default node pose is the bind pose, our skinning must give back POSITION
    (placed by the mesh node), an independent check of the skinning code."""
    rig = read_gltf(realdata / name)
    world = rig.node_world_matrices()
    homo = np.c_[rig.local_positions, np.ones(len(rig.local_positions))]
    stored = np.einsum("nij,nj->ni", world[rig.vertex_node], homo)[:, :3]
    height = np.ptp(stored[:, 1])
    assert np.abs(rig.rest_vertices() - stored).max() / height < 1e-4


def test_realdata_clips_move_the_mesh(realdata):
    rig = read_gltf(realdata / "quaternius/KnightCharacter.glb")
    clip = "HumanArmature|Walking"
    assert clip in rig.clips and rig.clip_duration(clip) > 0
    times = rig.frame_times(clip)
    posed = rig.posed_vertices(clip, times[len(times) // 2])
    rest = rig.rest_vertices()
    height = np.ptp(rest[:, 1])
    moved = np.linalg.norm(posed - rest, axis=1) / height
    assert 0.01 < moved.mean() < 0.5
    # edge lengths survive skinning roughly (a rig, not an explosion)
    e = rig.faces[:, :2]
    ratio = np.linalg.norm(posed[e[:, 0]] - posed[e[:, 1]], axis=1) / \
        np.maximum(np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1), 1e-9)
    assert np.median(ratio) == pytest.approx(1, abs=0.05)
    with pytest.raises(KeyError, match="no animation clip"):
        rig.posed_vertices("Moonwalk", 0.0)


def test_zpt_info(realdata, capsys, tmp_path):
    assert zpt(["info", str(realdata / "khronos/Fox.glb")]) == 0
    out = capsys.readouterr().out
    assert "24 joints" in out and "'Walk'" in out
    (tmp_path / "bad.obj").write_text("v 0 0 0\n")
    assert zpt(["info", str(tmp_path / "bad.obj")]) == 3
    assert "bad.obj" in capsys.readouterr().err


def test_animated_glb_and_sequences_keep_vertex_order(tmp_path, sphere):
    import trimesh

    from zpt_lib.io import read_gltf, read_mesh, save_animated_glb, save_sequence

    v, f = sphere
    frames = np.stack([v * (1 + 0.1 * t) for t in range(4)]).astype(np.float32)
    glb = save_animated_glb(tmp_path / "clip.glb", v, f, frames, fps=24)
    rig = read_gltf(glb)
    assert np.allclose(rig.rest_vertices(), v) and np.array_equal(rig.faces, f)
    assert isinstance(trimesh.load(glb, process=False), (trimesh.Scene, trimesh.Trimesh))
    files = save_sequence(tmp_path / "seq", frames, f, fmt="ply")
    assert [p.name for p in files] == [f"frame_{i:04d}.ply" for i in range(4)]
    back, back_faces = read_mesh(files[2])
    assert np.allclose(back, frames[2], atol=1e-5) and np.array_equal(back_faces, f)


def test_sequences_refuse_a_non_empty_folder_and_leave_nothing(tmp_path, sphere):
    from zpt_lib.character import MeshError
    from zpt_lib.io import save_animated_glb, save_sequence

    v, f = sphere
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    with pytest.raises(MeshError, match="not empty"):
        save_sequence(tmp_path / "taken", v[None], f)
    with pytest.raises(MeshError, match="frames must be"):
        save_animated_glb(tmp_path / "bad.glb", v, f, v[None, :-1])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]
    assert [p.name for p in (tmp_path / "taken").iterdir()] == ["keep.txt"]
