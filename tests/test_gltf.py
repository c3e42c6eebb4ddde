"""glTF as it comes: Draco, external buffers read safely, sparse accessors, unsupported extensions named."""

import base64
import json

import numpy as np
import pytest

from zpt_lib.character import MeshError
from zpt_lib.gltf import read_gltf
from zpt_lib.io import load_character


def test_a_draco_compressed_file_is_decoded_not_read_as_zeros(realdata):
    path = realdata / "quaternius" / "Space_Astronaut_FinnTheFrog.glb"
    rig = read_gltf(path)
    assert len(rig.local_positions) == 8046 and np.ptp(rig.local_positions, 0).min() > 0.1
    assert rig.weights.sum(0).max() > 100  # the skin weights were decoded too
    assert np.allclose(rig.weights.sum(1), 1, atol=1e-4)
    c = load_character(path)
    assert np.isclose(np.ptp(c.vertices[:, 1]), 1.0)


def _as_gltf_with_bin(realdata, folder, bin_name="knight data.bin"):
    """The Knight as a .gltf beside an external .bin (URI percent-encoded, as exporters write it)."""
    import pygltflib

    g = pygltflib.GLTF2().load(str(realdata / "quaternius" / "KnightCharacter.glb"))
    blob = g.binary_blob()
    (folder / bin_name).write_bytes(blob)
    doc = json.loads(g.to_json())
    doc["buffers"] = [{"byteLength": len(blob), "uri": bin_name.replace(" ", "%20")}]
    path = folder / "knight.gltf"
    path.write_text(json.dumps(doc))
    return path, doc


def test_an_external_buffer_with_a_percent_encoded_uri_reads_like_the_glb(realdata, tmp_path):
    path, _ = _as_gltf_with_bin(realdata, tmp_path)
    ours = load_character(path)
    glb = load_character(realdata / "quaternius" / "KnightCharacter.glb")
    assert np.allclose(ours.vertices, glb.vertices) and ours.joint_names == glb.joint_names


@pytest.mark.parametrize("uri, message", [("../outside.bin", "outside the model's folder"),
                                          ("/etc/passwd", "outside the model's folder"),
                                          ("https://example.org/a.bin", "only files beside the model"),
                                          ("missing.bin", "missing")])
def test_buffer_uris_that_cannot_be_read_are_refused_by_name(realdata, tmp_path, uri, message):
    path, doc = _as_gltf_with_bin(realdata, tmp_path)
    (tmp_path.parent / "outside.bin").write_bytes(b"\0" * 16)
    doc["buffers"][0]["uri"] = uri
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshError, match=message) as err:
        read_gltf(path)
    assert str(path) in str(err.value)


def test_a_short_buffer_names_both_files(realdata, tmp_path):
    path, doc = _as_gltf_with_bin(realdata, tmp_path)
    bin_path = tmp_path / "knight data.bin"
    bin_path.write_bytes(bin_path.read_bytes()[:1000])
    with pytest.raises(MeshError, match="holds 1000 bytes") as err:
        read_gltf(path)
    assert str(path) in str(err.value) and "knight data.bin" in str(err.value)
    doc["buffers"][0].pop("byteLength")  # without the stated length, the accessor check still catches it
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshError, match="reads past the end"):
        read_gltf(path)


def test_a_required_extension_we_do_not_read_is_named(realdata, tmp_path):
    path, doc = _as_gltf_with_bin(realdata, tmp_path)
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["EXT_meshopt_compression"]
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshError, match="EXT_meshopt_compression"):
        read_gltf(path)


def _triangle_gltf(tmp_path, sparse: bool):
    """One triangle, its third vertex moved by a sparse accessor when ``sparse``."""
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    moved_index, moved_value = np.array([2], np.uint16), np.array([[0, 2, 0]], np.float32)
    blob = positions.tobytes() + moved_index.tobytes() + b"\0\0" + moved_value.tobytes()
    accessor = {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                "min": [0, 0, 0], "max": [1, 2 if sparse else 1, 0]}
    if sparse:
        accessor["sparse"] = {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                              "values": {"bufferView": 2}}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}], "accessors": [accessor],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 2},
                           {"buffer": 0, "byteOffset": 40, "byteLength": 12}],
           "buffers": [{"byteLength": len(blob),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]}
    path = tmp_path / "triangle.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_sparse_accessors_replace_the_listed_elements(tmp_path):
    rig = read_gltf(_triangle_gltf(tmp_path, sparse=True))
    assert np.allclose(rig.rest_vertices(), [[0, 0, 0], [1, 0, 0], [0, 2, 0]])
    assert np.allclose(read_gltf(_triangle_gltf(tmp_path, sparse=False)).rest_vertices()[2], [0, 1, 0])


def test_zpt_refuses_a_bad_gltf_with_exit_3_and_writes_nothing(realdata, tmp_path, capsys):
    from zpt_lib.cli import main

    path, doc = _as_gltf_with_bin(realdata, tmp_path)
    doc["buffers"][0]["uri"] = "../outside.bin"
    path.write_text(json.dumps(doc))
    out = tmp_path / "posed.obj"
    code = main(["transfer", str(path), "--pose-from", str(realdata / "cmu" / "131_01.bvh"), "-o", str(out)])
    assert code == 3 and not out.exists()
    assert "outside the model's folder" in capsys.readouterr().err


def test_every_input_error_is_a_zpt_error_with_an_exit_code():
    from zpt_lib.bvh import BVHError
    from zpt_lib.checkpoints import CheckpointError
    from zpt_lib.errors import ZptError
    from zpt_lib.retarget import UnmappedJointsError
    from zpt_lib.rigmap import StructureError

    for cls in (MeshError, BVHError, UnmappedJointsError, StructureError, CheckpointError):
        assert issubclass(cls, ZptError) and issubclass(cls, ValueError)
    assert MeshError.exit_code == 3 and CheckpointError.exit_code == 4


def test_a_quantized_mesh_reads_as_floats(tmp_path):
    """KHR_mesh_quantization: normalised 16-bit positions, scaled back by the node."""
    positions = np.array([[0, 0, 0], [32767, 0, 0], [0, 32767, 0]], np.int16)
    blob = positions.tobytes() + b"\0\0"
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "extensionsUsed": ["KHR_mesh_quantization"], "extensionsRequired": ["KHR_mesh_quantization"],
           "nodes": [{"mesh": 0, "scale": [2.0, 2.0, 2.0]}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "accessors": [{"bufferView": 0, "componentType": 5122, "normalized": True, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [32767, 32767, 0]}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 18, "byteStride": 6}],
           "buffers": [{"byteLength": len(blob),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}]}
    path = tmp_path / "quantized.gltf"
    path.write_text(json.dumps(doc))
    assert np.allclose(read_gltf(path).rest_vertices(), [[0, 0, 0], [2, 0, 0], [0, 2, 0]], atol=1e-4)
