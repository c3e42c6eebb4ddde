"""glTF 2.0 files (.glb and .gltf): meshes, skins and animation clips, read as a careful loader does.

The reader goes in small steps: the JSON document (pygltflib), the buffers (embedded, data URIs, or
``.bin`` files beside the model: percent-decoded, never outside the model's folder, their length
checked), accessors (strided, normalised, sparse), primitives (plain or Draco-compressed,
``KHR_draco_mesh_compression`` through DracoPy; ``KHR_mesh_quantization`` integer attributes), then
the node tree, skins and clips. What is still unsupported is an error naming the extension, never a
traceback or a silent zero mesh.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from zpt_lib.character import MeshError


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


def _normalised(values: np.ndarray, normalized: bool | None) -> np.ndarray:
    """Integer attributes flagged ``normalized`` (KHR_mesh_quantization, weights as bytes) as floats in [0, 1]."""
    if normalized and values.dtype.kind in "ui":
        return values.astype(np.float32) / np.iinfo(values.dtype).max
    return values


def _vertex_skin(attributes: dict, n: int):
    """Joint slots (n, 4k) and weights (n, 4k), renormalised, from the JOINTS_k / WEIGHTS_k attributes."""
    joints, weights, k = [], [], 0
    while f"JOINTS_{k}" in attributes and f"WEIGHTS_{k}" in attributes:
        joints.append(attributes[f"JOINTS_{k}"].astype(np.int64))
        weights.append(attributes[f"WEIGHTS_{k}"].astype(np.float64))
        k += 1
    if not joints:
        return np.zeros((n, 4), np.int64), np.zeros((n, 4))
    w = np.concatenate(weights, axis=1)
    total = w.sum(axis=1, keepdims=True)
    return np.concatenate(joints, axis=1), np.divide(w, total, out=np.zeros_like(w), where=total > 0)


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


#: Extensions this reader handles; required ones outside it (and outside materials, textures and
#: lights, which do not change the geometry) are refused with their name.
SUPPORTED_EXTENSIONS = ("KHR_draco_mesh_compression", "KHR_mesh_quantization")
_HARMLESS_PREFIXES = ("KHR_materials_", "KHR_texture_", "EXT_texture_", "KHR_lights_", "KHR_xmp")


class _GltfReader:
    """One file read in steps: document, buffers, accessors, primitives, then nodes, skins, clips."""

    def __init__(self, path: Path):
        import pygltflib

        self.path = path
        try:
            self.gltf = pygltflib.GLTF2().load(str(path))
        except Exception as err:
            raise MeshError(f"{path}: not a readable glTF file ({err})") from err
        if self.gltf is None:
            raise MeshError(f"{path}: not a readable glTF file")
        for name in self.gltf.extensionsRequired or []:
            if name not in SUPPORTED_EXTENSIONS and not name.startswith(_HARMLESS_PREFIXES):
                raise MeshError(f"{path}: needs the glTF extension {name}, which this reader does not support "
                                f"(supported: {', '.join(SUPPORTED_EXTENSIONS)})")
        self._buffers = {}

    # -- buffers and accessors --------------------------------------------------------------

    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            self._buffers[index] = self._read_buffer(index)
        return self._buffers[index]

    def _read_buffer(self, index: int) -> bytes:
        buf = self.gltf.buffers[index]
        where = f"buffer {index}"
        if buf.uri is None:
            data = self.gltf.binary_blob()
            if data is None:
                raise MeshError(f"{self.path}: {where} has no data (a .glb without its binary chunk)")
        elif buf.uri.startswith("data:"):
            import base64

            try:
                data = base64.b64decode(buf.uri.split(",", 1)[1])
            except (IndexError, ValueError) as err:
                raise MeshError(f"{self.path}: {where} is a malformed data URI ({err})") from err
        else:
            target = self._buffer_file(buf.uri, where)
            data = target.read_bytes()
            where = f"{where} ({target})"
        if buf.byteLength is not None and len(data) < buf.byteLength:
            raise MeshError(f"{self.path}: {where} holds {len(data)} bytes, the file says {buf.byteLength}")
        return data

    def _buffer_file(self, uri: str, where: str) -> Path:
        """The .bin file a relative URI names: percent-decoded, inside the model's folder, present."""
        from urllib.parse import unquote, urlparse

        if urlparse(uri).scheme not in ("",):
            raise MeshError(f"{self.path}: {where} is {uri!r}; only files beside the model are read")
        relative = unquote(uri)
        folder = self.path.parent.resolve()
        target = (folder / relative).resolve()
        if Path(relative).is_absolute() or folder not in target.parents:
            raise MeshError(f"{self.path}: {where} points outside the model's folder ({uri!r}); refused")
        if not target.is_file():
            raise MeshError(f"{self.path}: its {where} file {target} is missing")
        return target

    def _view(self, index: int, offset: int, length: int, what: str) -> memoryview:
        """``length`` bytes of buffer view ``index`` from ``offset``, checked against the view and its buffer."""
        view = self.gltf.bufferViews[index]
        data = self.buffer(view.buffer)
        start = (view.byteOffset or 0) + offset
        end = start + length
        if offset + length > view.byteLength or end > len(data):
            source = self.gltf.buffers[view.buffer].uri or "the binary chunk"
            raise MeshError(f"{self.path}: {what} reads past the end of buffer view {index} "
                            f"(in {source}: {end} bytes needed, {len(data)} there)")
        return memoryview(data)[start:end]

    def accessor(self, index: int) -> np.ndarray:
        acc = self.gltf.accessors[index]
        dtype, width = np.dtype(_COMPONENT[acc.componentType]), _WIDTH[acc.type]
        if acc.bufferView is None:
            out = np.zeros((acc.count, width), dtype)
        else:
            stride = self.gltf.bufferViews[acc.bufferView].byteStride or dtype.itemsize * width
            length = stride * (acc.count - 1) + dtype.itemsize * width if acc.count else 0
            raw = np.frombuffer(self._view(acc.bufferView, acc.byteOffset or 0, length, f"accessor {index}"),
                                np.uint8)
            rows = np.lib.stride_tricks.as_strided(raw, shape=(acc.count, dtype.itemsize * width),
                                                   strides=(stride, 1))
            out = np.ascontiguousarray(rows).view(dtype).reshape(acc.count, width)
        if acc.sparse is not None:
            out = self._apply_sparse(index, acc, out.copy(), dtype, width)
        return _normalised(out, acc.normalized)

    def _apply_sparse(self, index, acc, out, dtype, width):
        """Sparse accessors: ``count`` elements replaced at the listed indices (glTF 2.0, 3.6.2.3)."""
        sparse = acc.sparse
        idx_type = np.dtype(_COMPONENT[sparse.indices.componentType])
        where = np.frombuffer(self._view(sparse.indices.bufferView, sparse.indices.byteOffset or 0,
                                         idx_type.itemsize * sparse.count, f"accessor {index}'s sparse indices"),
                              idx_type).astype(np.int64)
        values = np.frombuffer(self._view(sparse.values.bufferView, sparse.values.byteOffset or 0,
                                          dtype.itemsize * width * sparse.count, f"accessor {index}'s sparse values"),
                               dtype).reshape(sparse.count, width)
        if where.size and (where.min() < 0 or where.max() >= acc.count):
            raise MeshError(f"{self.path}: accessor {index}'s sparse indices fall outside its {acc.count} elements")
        out[where] = values
        return out

    # -- primitives ---------------------------------------------------------------------------

    def primitive(self, prim, skinned: bool):
        """(positions (n, 3), triangles (f, 3), joints (n, 4k), weights (n, 4k)) of one primitive."""
        draco = (prim.extensions or {}).get("KHR_draco_mesh_compression")
        if draco is not None:
            attributes, faces = self._decode_draco(prim, draco)
        else:
            attributes = {"POSITION": self.accessor(prim.attributes.POSITION)}
            for k in range(8):
                for key in (f"JOINTS_{k}", f"WEIGHTS_{k}"):
                    if getattr(prim.attributes, key, None) is not None:
                        attributes[key] = self.accessor(getattr(prim.attributes, key))
            n = len(attributes["POSITION"])
            faces = (self.accessor(prim.indices).astype(np.int64).reshape(-1, 3) if prim.indices is not None
                     else np.arange(n - n % 3).reshape(-1, 3))
        pos = attributes["POSITION"].astype(np.float64)
        if faces.size and (faces.min() < 0 or faces.max() >= len(pos)):
            raise MeshError(f"{self.path}: a primitive's indices point past its {len(pos)} vertices")
        joints, weights = _vertex_skin(attributes, len(pos)) if skinned else \
            (np.zeros((len(pos), 4), np.int64), np.zeros((len(pos), 4)))
        return pos, faces, joints, weights

    def _decode_draco(self, prim, draco):
        """A Draco-compressed primitive: its attributes, by the ids the extension lists, and triangles."""
        try:
            import DracoPy
        except ImportError as err:
            raise MeshError(f"{self.path}: its meshes are Draco-compressed (KHR_draco_mesh_compression); "
                            "install DracoPy to read them: pip install DracoPy") from err
        view = self.gltf.bufferViews[draco["bufferView"]]
        blob = bytes(self._view(draco["bufferView"], 0, view.byteLength, "a Draco-compressed primitive"))
        try:
            mesh = DracoPy.decode(blob)
        except Exception as err:  # DracoPy raises its own failure types
            raise MeshError(f"{self.path}: a Draco-compressed primitive could not be decoded ({err})") from err
        attributes = {}
        for name, unique_id in draco.get("attributes", {}).items():
            if name != "POSITION" and not name.startswith(("JOINTS_", "WEIGHTS_")):
                continue
            found = mesh.get_attribute_by_unique_id(unique_id)
            if found is None:
                raise MeshError(f"{self.path}: the Draco data has no attribute {unique_id} ({name})")
            accessor = self.gltf.accessors[getattr(prim.attributes, name)]
            data = np.asarray(found["data"]).reshape(accessor.count, -1)
            attributes[name] = _normalised(data.astype(_COMPONENT[accessor.componentType]), accessor.normalized)
        if "POSITION" not in attributes:
            raise MeshError(f"{self.path}: a Draco-compressed primitive has no POSITION attribute")
        return attributes, np.asarray(mesh.faces, np.int64).reshape(-1, 3)

    # -- the scene ----------------------------------------------------------------------------

    def _node_tree(self):
        nodes = self.gltf.nodes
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
        return parents, trs

    def _skins(self):
        return [(list(s.joints), self.accessor(s.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
                 if s.inverseBindMatrices is not None else np.tile(np.eye(4), (len(s.joints), 1, 1)))
                for s in self.gltf.skins]

    def read(self) -> GltfRig:
        g = self.gltf
        parents, trs = self._node_tree()
        positions, faces, vnode, vskin, sj, sw = [], [], [], [], [], []
        offset = 0
        for n in self._scene_nodes(parents):
            node = g.nodes[n]
            if node.mesh is None:
                continue
            for prim in g.meshes[node.mesh].primitives:
                if (prim.mode if prim.mode is not None else 4) != 4 or prim.attributes.POSITION is None:
                    continue  # points and lines are not surfaces
                skinned = node.skin is not None and prim.attributes.JOINTS_0 is not None
                pos, idx, joints, weights = self.primitive(prim, skinned)
                positions.append(pos)
                faces.append(idx + offset)
                vnode.append(np.full(len(pos), n))
                vskin.append(np.full(len(pos), node.skin if skinned else -1))
                sj.append(joints)
                sw.append(weights)
                offset += len(pos)
        if not positions:
            raise MeshError(f"{self.path}: the glTF holds no triangle mesh")
        width = max(a.shape[1] for a in sj)

        def pad(arrs):  # primitives may carry different numbers of JOINTS_n/WEIGHTS_n sets
            return np.concatenate([np.pad(a, ((0, 0), (0, width - a.shape[1]))) for a in arrs])

        rig = GltfRig(
            path=str(self.path), node_names=[nd.name or f"node{i}" for i, nd in enumerate(g.nodes)],
            node_parents=parents, node_trs=trs, faces=np.concatenate(faces),
            local_positions=np.concatenate(positions), vertex_node=np.concatenate(vnode),
            vertex_skin=np.concatenate(vskin), skins=self._skins(), skin_joints=pad(sj), skin_weights=pad(sw),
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
