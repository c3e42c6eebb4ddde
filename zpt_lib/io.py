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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from zpt_lib.character import Character, MeshError, validate_mesh
from zpt_lib.geometry import normalise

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


def load_character(path, up: str = "y", name: str | None = None) -> Character:
    """Load a mesh file into the :class:`Character` contract (normalised frame, file order).

    A rigged glTF also fills ``skin_weights``, ``joints``, ``joint_names`` and ``joint_parents``
    (GT for evaluation), and ``meta["rig"]`` holds its :class:`GltfRig` for posing clips.
    """
    path = Path(path)
    name = name or path.stem
    if path.suffix.lower() in (".glb", ".gltf"):
        rig = read_gltf(path)
        vertices, faces = validate_mesh(rig.rest_vertices(), rig.faces, str(path))
        normalised, transform = _normalise(vertices, up, path)
        has_skin = rig.n_joints > 0
        return Character(
            normalised, faces, name=name, transform=transform,
            skin_weights=rig.weights if has_skin else None,
            joints=transform.to_normalised(rig.rest_joint_positions()) if has_skin else None,
            joint_names=rig.joint_names if has_skin else None,
            joint_parents=rig.joint_parents if has_skin else None,
            meta={"file": str(path), "rig": rig if has_skin else None,
                  "clips": list(rig.clips) if has_skin else []})
    vertices, faces = read_mesh(path)
    normalised, transform = _normalise(vertices, up, path)
    return Character(normalised, faces, name=name, transform=transform, meta={"file": str(path)})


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
    blobs, views, accessors = [], [], []

    def add(array, kind, target=None, minmax=False):
        data = np.ascontiguousarray(array).tobytes()
        offset = sum(len(b) for b in blobs)
        blobs.append(data + b"\0" * (-len(data) % 4))
        views.append(g.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        comp = g.UNSIGNED_INT if array.dtype == np.uint32 else g.FLOAT
        acc = g.Accessor(bufferView=len(views) - 1, componentType=comp, count=len(array), type=kind)
        if minmax:
            acc.min, acc.max = np.atleast_1d(array.min(0)).tolist(), np.atleast_1d(array.max(0)).tolist()
        accessors.append(acc)
        return len(accessors) - 1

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
        accessors=accessors, bufferViews=views, buffers=[g.Buffer(byteLength=sum(len(b) for b in blobs))])
    gltf.set_binary_blob(b"".join(blobs))
    with atomic_path(path) as tmp:
        gltf.save_binary(str(tmp))
    return path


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


# ---------------------------------------------------------------------------------------------
# glTF: meshes, skins, animations
# ---------------------------------------------------------------------------------------------

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
              5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _quat_to_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _trs_matrix(t, r, s):
    m = np.eye(4)
    m[:3, :3] = _quat_to_matrix(r) * np.asarray(s)[None, :]
    m[:3, 3] = t
    return m


def _slerp(q0, q1, u):
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    dot = float(np.dot(q0, q1))
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + u * (q1 - q0)
    else:
        theta = np.arccos(dot)
        q = (np.sin((1 - u) * theta) * q0 + np.sin(u * theta) * q1) / np.sin(theta)
    return q / np.linalg.norm(q)


@dataclass
class _Channel:
    node: int
    path: str  # translation | rotation | scale
    times: np.ndarray
    values: np.ndarray  # (T, 3|4), or (T, 3, 3|4) for CUBICSPLINE (in-tangent, value, out-tangent)
    interpolation: str

    def sample(self, t: float) -> np.ndarray:
        times, values = self.times, self.values
        cubic = self.interpolation == "CUBICSPLINE"
        key = (lambda i: values[i, 1]) if cubic else (lambda i: values[i])
        if t <= times[0] or len(times) == 1:
            return key(0)
        if t >= times[-1]:
            return key(len(times) - 1)
        i = int(np.searchsorted(times, t, side="right")) - 1
        dt = times[i + 1] - times[i]
        u = (t - times[i]) / dt
        if self.interpolation == "STEP":
            return key(i)
        if cubic:  # glTF spec: Hermite spline with the stored tangents
            p0, m0 = values[i, 1], values[i, 2] * dt
            p1, m1 = values[i + 1, 1], values[i + 1, 0] * dt
            u2, u3 = u * u, u * u * u
            v = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 \
                + (u3 - u2) * m1
            return v / np.linalg.norm(v) if self.path == "rotation" else v
        if self.path == "rotation":
            return _slerp(values[i], values[i + 1], u)
        return (1 - u) * values[i] + u * values[i + 1]


@dataclass
class GltfRig:
    """A glTF scene read for posing: one vertex list over all its triangle primitives.

    ``weights`` (N, J) are over ``joint_names`` (the union of the file's skins, parents first).
    Vertices of unskinned meshes follow their node (rigidly) and are bound to their nearest
    ancestor joint in ``weights``.
    """

    path: str
    node_names: list
    node_parents: np.ndarray
    node_trs: list  # default (t, r, s) or a fixed matrix per node
    faces: np.ndarray
    local_positions: np.ndarray  # (N, 3) POSITION as stored
    vertex_node: np.ndarray  # (N,) mesh node of each vertex
    vertex_skin: np.ndarray  # (N,) skin index or -1
    skins: list  # per skin: (joint node indices, inverse bind matrices (J, 4, 4))
    skin_joints: np.ndarray  # (N, 4k) joint slots (into the vertex's skin)
    skin_weights: np.ndarray  # (N, 4k)
    joint_nodes: list
    joint_parents: np.ndarray
    weights: np.ndarray
    clips: dict = field(default_factory=dict)  # name -> list of _Channel

    @property
    def joint_names(self) -> list:
        return [self.node_names[n] for n in self.joint_nodes]

    @property
    def n_joints(self) -> int:
        return len(self.joint_nodes)

    def clip_duration(self, clip: str) -> float:
        channels = self._clip(clip)
        return float(max(c.times[-1] for c in channels)) if channels else 0.0

    def frame_times(self, clip: str, fps: float = 30.0) -> np.ndarray:
        """Times of the frames of ``clip`` at ``fps`` (at least one frame)."""
        return np.arange(int(np.floor(self.clip_duration(clip) * fps + 1e-6)) + 1) / fps

    def _clip(self, clip):
        if clip not in self.clips:
            raise KeyError(f"{self.path}: no animation clip {clip!r}; clips: {', '.join(self.clips) or 'none'}")
        return self.clips[clip]

    def node_world_matrices(self, clip: str | None = None, time: float = 0.0, source: "GltfRig | None" = None) -> np.ndarray:
        """(nodes, 4, 4) world matrices at the default pose, or at ``time`` of ``clip``.

        ``source``: another rig whose ``clip`` is played on this one by copying its joint
        rotations by node name (translations and scales stay this rig's: its own bone lengths).
        Two rigs that share a skeleton's names (the Quaternius animals) swap motions this way."""
        trs = [list(x) if isinstance(x, tuple) else x for x in self.node_trs]
        if clip is not None:
            index = {n: i for i, n in enumerate(self.node_names)}
            for channel in (source or self)._clip(clip):
                node = channel.node
                if source is not None:
                    name = source.node_names[node]
                    if channel.path != "rotation" or name not in index:
                        continue
                    node = index[name]
                entry = trs[node]
                if isinstance(entry, np.ndarray):
                    continue  # a node given by a matrix cannot be animated (glTF spec)
                entry[{"translation": 0, "rotation": 1, "scale": 2}[channel.path]] = channel.sample(time)
        world = np.zeros((len(trs), 4, 4))
        for n in self._node_order():
            local = trs[n] if isinstance(trs[n], np.ndarray) else _trs_matrix(*trs[n])
            p = self.node_parents[n]
            world[n] = local if p < 0 else world[p] @ local
        return world

    def _node_order(self):
        order, seen = [], set()

        def visit(n):
            if n in seen:
                return
            p = self.node_parents[n]
            if p >= 0:
                visit(p)
            seen.add(n)
            order.append(n)

        for n in range(len(self.node_parents)):
            visit(n)
        return order

    def posed_vertices(self, clip: str | None = None, time: float = 0.0, source: "GltfRig | None" = None) -> np.ndarray:
        """All vertices (N, 3) in the file's frame, skinned at the default pose or a clip time
        (of ``source``'s clip, see :meth:`node_world_matrices`)."""
        world = self.node_world_matrices(clip, time, source)
        out = np.zeros_like(self.local_positions)
        homo = np.concatenate([self.local_positions, np.ones((len(out), 1))], axis=1)
        rigid = self.vertex_skin < 0
        out[rigid] = np.einsum("nij,nj->ni", world[self.vertex_node[rigid]], homo[rigid])[:, :3]
        for s, (joints, ibm) in enumerate(self.skins):
            sel = self.vertex_skin == s
            if not sel.any():
                continue
            joint_mats = world[joints] @ ibm  # (J_s, 4, 4)
            blended = np.einsum("nk,nkij->nij", self.skin_weights[sel], joint_mats[self.skin_joints[sel]])
            out[sel] = np.einsum("nij,nj->ni", blended, homo[sel])[:, :3]
        return out.astype(np.float32)

    def rest_vertices(self) -> np.ndarray:
        return self.posed_vertices()

    def joint_positions(self, clip: str | None = None, time: float = 0.0, source: "GltfRig | None" = None) -> np.ndarray:
        """World positions (J, 3) of the joints, in the file's frame."""
        return self.node_world_matrices(clip, time, source)[self.joint_nodes, :3, 3].astype(np.float32)

    def rest_joint_positions(self) -> np.ndarray:
        return self.joint_positions()


class _GltfReader:
    def __init__(self, path: Path):
        import pygltflib

        self.path = path
        try:
            self.gltf = pygltflib.GLTF2().load(str(path))
        except Exception as err:
            raise MeshError(f"{path}: not a readable glTF file ({err})") from err
        if self.gltf is None:
            raise MeshError(f"{path}: not a readable glTF file")
        self._buffers = {}

    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            buf = self.gltf.buffers[index]
            if buf.uri is None:
                data = self.gltf.binary_blob()
            elif buf.uri.startswith("data:"):
                import base64

                data = base64.b64decode(buf.uri.split(",", 1)[1])
            else:
                data = (self.path.parent / buf.uri).read_bytes()
            if data is None:
                raise MeshError(f"{self.path}: buffer {index} has no data")
            self._buffers[index] = data
        return self._buffers[index]

    def accessor(self, index: int) -> np.ndarray:
        acc = self.gltf.accessors[index]
        if acc.sparse is not None:
            raise MeshError(f"{self.path}: sparse accessors are not supported (accessor {index})")
        dtype = np.dtype(_COMPONENT[acc.componentType])
        width = _WIDTH[acc.type]
        if acc.bufferView is None:
            return np.zeros((acc.count, width), dtype)
        view = self.gltf.bufferViews[acc.bufferView]
        data = self.buffer(view.buffer)
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        stride = view.byteStride or dtype.itemsize * width
        raw = np.frombuffer(data, dtype=np.uint8, count=stride * (acc.count - 1) + dtype.itemsize * width,
                            offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(acc.count, dtype.itemsize * width),
                                               strides=(stride, 1))
        out = np.ascontiguousarray(rows).view(dtype).reshape(acc.count, width)
        if acc.normalized and dtype.kind in "ui":
            out = out.astype(np.float32) / np.iinfo(dtype).max
        return out

    def read(self) -> GltfRig:
        g = self.gltf
        nodes = g.nodes
        parents = np.full(len(nodes), -1, np.int64)
        for i, node in enumerate(nodes):
            for c in node.children or []:
                parents[c] = i
        trs = []
        for node in nodes:
            if node.matrix is not None:
                trs.append(np.asarray(node.matrix, float).reshape(4, 4).T)  # column-major
            else:
                trs.append((np.asarray(node.translation or [0, 0, 0], float),
                            np.asarray(node.rotation or [0, 0, 0, 1], float),
                            np.asarray(node.scale or [1, 1, 1], float)))
        scene_nodes = self._scene_nodes(parents)
        skins = [(list(s.joints), self.accessor(s.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
                  if s.inverseBindMatrices is not None else np.tile(np.eye(4), (len(s.joints), 1, 1)))
                 for s in g.skins]
        positions, faces, vnode, vskin, sj, sw = [], [], [], [], [], []
        offset = 0
        for n in scene_nodes:
            node = nodes[n]
            if node.mesh is None:
                continue
            for prim in g.meshes[node.mesh].primitives:
                if (prim.mode if prim.mode is not None else 4) != 4 or prim.attributes.POSITION is None:
                    continue  # points and lines are not surfaces
                pos = self.accessor(prim.attributes.POSITION).astype(np.float64)
                idx = (self.accessor(prim.indices).astype(np.int64).reshape(-1, 3) if prim.indices is not None
                       else np.arange(len(pos)).reshape(-1, 3))
                positions.append(pos)
                faces.append(idx + offset)
                vnode.append(np.full(len(pos), n))
                skinned = node.skin is not None and prim.attributes.JOINTS_0 is not None
                vskin.append(np.full(len(pos), node.skin if skinned else -1))
                joints, weights = self._vertex_skin(prim, len(pos)) if skinned else \
                    (np.zeros((len(pos), 4), np.int64), np.zeros((len(pos), 4)))
                sj.append(joints)
                sw.append(weights)
                offset += len(pos)
        if not positions:
            raise MeshError(f"{self.path}: the glTF holds no triangle mesh")
        width = max(a.shape[1] for a in sj)

        def pad(arrs):  # primitives may carry different numbers of JOINTS_n/WEIGHTS_n sets
            return np.concatenate([np.pad(a, ((0, 0), (0, width - a.shape[1]))) for a in arrs])

        rig = GltfRig(
            path=str(self.path), node_names=[nd.name or f"node{i}" for i, nd in enumerate(nodes)],
            node_parents=parents, node_trs=trs, faces=np.concatenate(faces),
            local_positions=np.concatenate(positions), vertex_node=np.concatenate(vnode),
            vertex_skin=np.concatenate(vskin), skins=skins, skin_joints=pad(sj), skin_weights=pad(sw),
            joint_nodes=[], joint_parents=np.zeros(0, np.int64), weights=np.zeros((0, 0)),
            clips=self._clips())
        self._joint_table(rig)
        return rig

    def _scene_nodes(self, parents):
        g = self.gltf
        scene = g.scenes[g.scene or 0] if g.scenes else None
        roots = scene.nodes if scene is not None else [i for i, p in enumerate(parents) if p < 0]
        order, stack = [], list(reversed(roots))
        while stack:
            n = stack.pop()
            order.append(n)
            stack.extend(reversed(g.nodes[n].children or []))
        return order

    def _vertex_skin(self, prim, n):
        joints, weights, k = [], [], 0
        while getattr(prim.attributes, f"JOINTS_{k}", None) is not None:
            joints.append(self.accessor(getattr(prim.attributes, f"JOINTS_{k}")).astype(np.int64))
            weights.append(self.accessor(getattr(prim.attributes, f"WEIGHTS_{k}")).astype(np.float64))
            k += 1
        w = np.concatenate(weights, axis=1)
        total = w.sum(axis=1, keepdims=True)
        return np.concatenate(joints, axis=1), np.divide(w, total, out=np.zeros_like(w), where=total > 0)

    def _clips(self):
        clips = {}
        for i, anim in enumerate(self.gltf.animations):
            channels = []
            for ch in anim.channels:
                if ch.target.node is None or ch.target.path not in ("translation", "rotation", "scale"):
                    continue  # morph-target weights do not move a skin
                sampler = anim.samplers[ch.sampler]
                times = self.accessor(sampler.input).astype(np.float64).ravel()
                values = self.accessor(sampler.output).astype(np.float64)
                interp = sampler.interpolation or "LINEAR"
                if interp == "CUBICSPLINE":
                    values = values.reshape(len(times), 3, -1)
                channels.append(_Channel(ch.target.node, ch.target.path, times, values, interp))
            clips[anim.name or f"clip{i}"] = channels
        return clips

    @staticmethod
    def _joint_table(rig: GltfRig):
        """Union of the skins' joints, parents first, and dense weights (N, J) over them."""
        joint_set = sorted({j for joints, _ in rig.skins for j in joints})
        order = [n for n in rig._node_order() if n in set(joint_set)]
        position = {n: i for i, n in enumerate(order)}

        def joint_ancestor(n):
            p = rig.node_parents[n]
            while p >= 0 and p not in position:
                p = rig.node_parents[p]
            return position.get(p, -1)

        rig.joint_nodes = order
        rig.joint_parents = np.array([joint_ancestor(n) for n in order], np.int64)
        weights = np.zeros((len(rig.local_positions), len(order)))
        rows = np.arange(len(weights))
        for s, (joints, _) in enumerate(rig.skins):
            sel = rig.vertex_skin == s
            cols = np.array([position[j] for j in joints])[rig.skin_joints[sel]]
            np.add.at(weights, (np.repeat(rows[sel], cols.shape[1]), cols.ravel()), rig.skin_weights[sel].ravel())
        for n in np.unique(rig.vertex_node[rig.vertex_skin < 0]):
            sel = (rig.vertex_skin < 0) & (rig.vertex_node == n)
            anc = position.get(n, joint_ancestor(n))
            if anc >= 0:
                weights[sel, anc] = 1
        rig.weights = weights.astype(np.float32)


def read_gltf(path) -> GltfRig:
    """Read a .glb/.gltf file: meshes, skins and animation clips (see :class:`GltfRig`)."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such file")
    return _GltfReader(path).read()
