"""Reading and writing characters: OBJ, PLY, STL, OFF, GLB/glTF (with skins and animations).

* The file's vertex order is kept exactly (no welding, no reordering): a mesh read, deformed and
  written back lines up vertex by vertex with the file. :func:`zpt_lib.geometry.weld` makes a
  welded *copy* where one surface is needed.
* For rigged glTF files we also read the skin (joints, inverse bind matrices, weights) and the
  animation clips, so a GT posed mesh can be computed at any clip time (:class:`GltfRig`).
  The rest mesh of a skinned glTF is its skinning at the default node pose (in several real files
  the default node pose is not the bind pose, so the raw POSITION array is not the rest mesh).
* Every error names the file and the problem (:class:`zpt_lib.character.MeshError`); writes go
  to a temporary file renamed into place, so nothing is left half-written.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from zpt_lib.character import Character, MeshError, validate_mesh
from zpt_lib.geometry import detect_up, normalise
from zpt_lib.gltf import GltfRig, read_gltf  # noqa: F401 (glTF reading lives in zpt_lib.gltf)

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


# ---------------------------------------------------------------------------------------------
# Plain meshes
# ---------------------------------------------------------------------------------------------

def read_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of an OBJ file in the file's own vertex order (polygons fanned)."""
    vertices, faces = [], []
    with open(path, "r", errors="replace") as fh:
        for line_no, line in enumerate(fh, 1):
            tokens = line.split()
            if not tokens:
                continue
            if tokens[0] == "v":
                try:
                    vertices.append([float(t) for t in tokens[1:4]])
                except ValueError:
                    raise MeshError(f"{path}: line {line_no}: a vertex with non-numeric coordinates")
            elif tokens[0] == "f":
                try:
                    idx = [int(t.split("/")[0]) for t in tokens[1:]]
                except ValueError:
                    raise MeshError(f"{path}: line {line_no}: a face with non-integer indices")
                idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]  # negative = relative
                faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    if not vertices:
        raise MeshError(f"{path}: no vertices found; is this an OBJ mesh file?")
    return np.asarray(vertices, np.float64), np.asarray(faces, np.int64).reshape(-1, 3)


def _read_with_trimesh(path):
    import trimesh

    try:
        mesh = trimesh.load(str(path), process=False, force="mesh")
    except Exception as err:  # trimesh raises many kinds; say which file and why
        raise MeshError(f"{path}: could not be read as a mesh ({err})") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.vertices) == 0:
        raise MeshError(f"{path}: holds no triangle mesh")
    return np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)


def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of any supported file, in the file's frame and vertex order."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(f"{path}: unsupported file type {suffix!r}; use one of {', '.join(MESH_SUFFIXES)}")
    if suffix == ".obj":
        vertices, faces = read_obj(path)
    elif suffix in (".glb", ".gltf"):
        asset = read_gltf(path)
        vertices, faces = asset.rest_vertices(), asset.faces
    else:
        vertices, faces = _read_with_trimesh(path)
    return validate_mesh(vertices, faces, str(path))


def load_character(path, up: str | None = None, name: str | None = None, category: str = "human") -> Character:
    """Load a mesh file into the :class:`Character` contract (normalised frame, file order).

    ``up``: the file's up axis, "y" or "z"; None reads it off the file: a glTF is Y-up by its spec
    (unless its skeleton stands along z), any other file from its rest shape
    (:func:`zpt_lib.geometry.detect_up`, ``category`` "human" or "quadruped"). ``meta["up"]`` says
    what was chosen and why. A rigged glTF also fills ``skin_weights``, ``joints``, ``joint_names``
    and ``joint_parents`` (GT for evaluation), and ``meta["rig"]`` holds its :class:`GltfRig`.
    """
    path = Path(path)
    name = name or path.stem
    if path.suffix.lower() in (".glb", ".gltf"):
        rig = read_gltf(path)
        vertices, faces = validate_mesh(rig.rest_vertices(), rig.faces, str(path))
        up_info = {"axis": up, "how": "given"} if up else _gltf_up(rig, category)
        normalised, transform = _normalise(vertices, up_info["axis"], path)
        has_skin = rig.n_joints > 0
        return Character(
            normalised, faces, name=name, transform=transform,
            skin_weights=rig.weights if has_skin else None,
            joints=transform.to_normalised(rig.rest_joint_positions()) if has_skin else None,
            joint_names=rig.joint_names if has_skin else None,
            joint_parents=rig.joint_parents if has_skin else None,
            meta={"file": str(path), "rig": rig if has_skin else None,
                  "clips": list(rig.clips) if has_skin else [], "up": up_info})
    vertices, faces = read_mesh(path)
    if up:
        up_info = {"axis": up, "how": "given"}
    else:
        guess = detect_up(vertices, category)
        up_info = {"axis": guess.axis, "how": f"read off the shape ({guess.reason})", "weak": guess.weak}
    normalised, transform = _normalise(vertices, up_info["axis"], path)
    return Character(normalised, faces, name=name, transform=transform, meta={"file": str(path), "up": up_info})


def _gltf_up(rig, category: str) -> dict:
    """glTF is Y-up by its spec; a human skeleton that stands along z overrules it."""
    if category == "human" and rig.n_joints:
        from zpt_lib.rigmap import StructureError, map_human_rig

        try:
            reading = map_human_rig(rig.joint_names, rig.joint_parents, rig.rest_joint_positions())
        except StructureError:
            reading = None
        if reading is not None and np.allclose(reading.up, [0, 0, 1]):
            return {"axis": "z", "how": "its skeleton stands along +z (against the glTF spec's +y)"}
    return {"axis": "y", "how": "glTF is Y-up by its spec"}


def _normalise(vertices, up, path):
    try:
        return normalise(vertices, up)
    except ValueError as err:
        raise MeshError(f"{path}: {err}") from err


def atomic_path(path):
    """Context helper: yields a temporary path beside ``path``; renamed onto it on success."""
    from contextlib import contextmanager

    @contextmanager
    def _cm():
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=target.suffix, dir=target.parent)
        os.close(fd)
        try:
            yield Path(tmp)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual mode
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
    return _cm()


def save_mesh(path, vertices, faces) -> Path:
    """Write a mesh (OBJ, PLY, STL, OFF or GLB) atomically, keeping the vertex order."""
    path = Path(path)
    vertices, faces = validate_mesh(vertices, faces, str(path))
    suffix = path.suffix.lower()
    if suffix not in (".obj", ".ply", ".stl", ".off", ".glb"):
        raise MeshError(f"{path}: cannot write {suffix!r} files; use .obj, .ply, .stl, .off or .glb")
    with atomic_path(path) as tmp:
        if suffix == ".obj":
            with open(tmp, "w") as fh:
                fh.write("# written by zpt_lib\n")
                np.savetxt(fh, vertices, fmt="v %.6f %.6f %.6f")
                np.savetxt(fh, faces + 1, fmt="f %d %d %d")
        else:
            import trimesh

            trimesh.Trimesh(vertices, faces, process=False).export(str(tmp), file_type=suffix[1:])
    return path


class GlbBuffers:
    """The binary chunk of a GLB being written: arrays become buffer views and accessors."""

    def __init__(self):
        self.blobs, self.views, self.accessors = [], [], []

    def add(self, array, kind, component, target=None, minmax: bool = False) -> int:
        """Append ``array`` (4-byte aligned); returns its accessor index. ``minmax``: store its bounds."""
        import pygltflib as g

        array = np.ascontiguousarray(array)
        data = array.tobytes()
        offset = sum(len(b) for b in self.blobs)
        self.blobs.append(data + b"\0" * (-len(data) % 4))
        self.views.append(g.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        acc = g.Accessor(bufferView=len(self.views) - 1, componentType=component, count=len(array), type=kind)
        if minmax:
            flat = array.reshape(len(array), -1)
            acc.min, acc.max = flat.min(0).tolist(), flat.max(0).tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def save(self, gltf, path) -> Path:
        """Attach the chunk to ``gltf`` (its accessors and views set from here) and write it atomically."""
        import pygltflib as g

        gltf.buffers = [g.Buffer(byteLength=sum(len(b) for b in self.blobs))]
        gltf.set_binary_blob(b"".join(self.blobs))
        with atomic_path(path) as tmp:
            gltf.save_binary(str(tmp))
        return Path(path)


def save_animated_glb(path, rest_vertices, faces, frames, fps: float = 30.0) -> Path:
    """Write a vertex animation as one GLB: the rest mesh plus one morph target per frame, played
    one after the other (STEP keys at ``fps``). Viewers that play glTF animations (Blender,
    three.js, the Khronos sample viewer) show the clip; the vertex order is the rest mesh's."""
    import pygltflib as g

    path = Path(path)
    rest, faces = validate_mesh(rest_vertices, faces, str(path))
    frames = np.asarray(frames, np.float32)
    if frames.ndim != 3 or frames.shape[1:] != rest.shape:
        raise MeshError(f"{path}: frames must be (T, {len(rest)}, 3), got {frames.shape}")
    T = len(frames)
    glb = GlbBuffers()

    def add(array, kind, target=None, minmax=False):
        return glb.add(array, kind, g.UNSIGNED_INT if array.dtype == np.uint32 else g.FLOAT, target, minmax)

    position = add(rest, g.VEC3, g.ARRAY_BUFFER, minmax=True)
    indices = add(faces.astype(np.uint32).ravel(), g.SCALAR, g.ELEMENT_ARRAY_BUFFER)
    targets = [{"POSITION": add(f - rest, g.VEC3, g.ARRAY_BUFFER, minmax=True)} for f in frames]
    times = add((np.arange(T) / fps).astype(np.float32), g.SCALAR, minmax=True)
    weights = add(np.eye(T, dtype=np.float32).ravel(), g.SCALAR)
    primitive = g.Primitive(attributes=g.Attributes(POSITION=position), indices=indices, targets=targets)
    gltf = g.GLTF2(
        scene=0, scenes=[g.Scene(nodes=[0])], nodes=[g.Node(mesh=0, name=path.stem)],
        meshes=[g.Mesh(primitives=[primitive], weights=[1.0] + [0.0] * (T - 1))],
        animations=[g.Animation(name="clip", samplers=[g.AnimationSampler(input=times, output=weights,
                                                                          interpolation="STEP")],
                                channels=[g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=0, path="weights"))])],
        accessors=glb.accessors, bufferViews=glb.views)
    return glb.save(gltf, path)


def save_sequence(folder, frames, faces, fmt: str = "obj", stem: str = "frame") -> list:
    """Write frames (T, N, 3) as ``folder/stem_0000.fmt`` ... into a new folder, atomically: the
    files go to a temporary folder renamed into place at the end (an existing non-empty folder is
    an error, so nothing is overwritten half-way)."""
    import shutil

    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise MeshError(f"{folder}: the folder exists and is not empty; choose a new one")
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".tmp-{folder.name}-", dir=folder.parent))
    try:
        names = [save_mesh(staging / f"{stem}_{i:04d}.{fmt}", v, faces).name for i, v in enumerate(frames)]
        if folder.exists():
            folder.rmdir()
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)  # mkdtemp makes a private folder; give the usual mode
        staging.rename(folder)
    finally:
        if staging.exists():
            shutil.rmtree(staging)
    return [folder / n for n in names]
