"""BVH motion capture files: the skeleton (names, parents, offsets), every frame's channels, and
forward kinematics to world joint positions and rotations.

Rotation channels are applied in the order the file lists them (``Zrotation Yrotation
Xrotation`` in the CMU files means R = Rz @ Ry @ Rx), as local rotations about each joint's
parent-aligned axes; positions are in the file's units (CMU: inches, y up).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from zpt_lib.errors import ZptError


class BVHError(ZptError):
    """A BVH file that cannot be read, with the file and the line named."""


@dataclass
class BVH:
    path: str
    names: list
    parents: np.ndarray
    offsets: np.ndarray  # (J, 3) in the parent's frame
    channels: list  # per joint: list of channel names
    frame_time: float
    motion: np.ndarray  # (T, total channels)

    @property
    def n_frames(self) -> int:
        return len(self.motion)

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    def local_transforms(self, frame: int):
        """Per joint: local rotation (3, 3) and translation (3,) at ``frame``."""
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"{self.path}: frame {frame} out of range (the file has {self.n_frames} frames)")
        values = self.motion[frame]
        rotations = np.tile(np.eye(3), (len(self.names), 1, 1))
        translations = self.offsets.copy()
        col = 0
        for j, chans in enumerate(self.channels):
            for name in chans:
                v = values[col]
                col += 1
                axis = name[0].lower()
                if name.endswith("position"):
                    translations[j]["xyz".index(axis)] += v
                else:
                    rotations[j] = rotations[j] @ _axis_rotation(axis, np.radians(v))
        return rotations, translations

    def world(self, frame: int):
        """World rotations (J, 3, 3) and positions (J, 3) of every joint at ``frame``."""
        rot, trans = self.local_transforms(frame)
        world_rot = np.zeros_like(rot)
        world_pos = np.zeros_like(trans)
        for j, p in enumerate(self.parents):
            if p < 0:
                world_rot[j], world_pos[j] = rot[j], trans[j]
            else:
                world_rot[j] = world_rot[p] @ rot[j]
                world_pos[j] = world_pos[p] + world_rot[p] @ trans[j]
        return world_rot, world_pos

    def rest_positions(self) -> np.ndarray:
        """Joint positions with every channel at zero (the file's rest pose)."""
        pos = np.zeros_like(self.offsets)
        for j, p in enumerate(self.parents):
            pos[j] = self.offsets[j] + (pos[p] if p >= 0 else 0)
        return pos


def _axis_rotation(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def read_bvh(path) -> BVH:
    """Parse a BVH file; a malformed one raises :class:`BVHError` naming the file and line."""
    path = Path(path)
    if not path.is_file():
        raise BVHError(f"{path}: no such file")
    lines = path.read_text(errors="replace").splitlines()
    names, parents, offsets, channels, stack = [], [], [], [], []
    i = 0

    def fail(msg):
        raise BVHError(f"{path}: line {i + 1}: {msg}")

    if not lines or lines[0].strip() != "HIERARCHY":
        raise BVHError(f"{path}: not a BVH file (it does not start with HIERARCHY)")
    i = 1
    pending_end = False
    while i < len(lines):
        tokens = lines[i].split()
        i += 1
        if not tokens:
            continue
        key = tokens[0]
        if key in ("ROOT", "JOINT"):
            names.append(tokens[1] if len(tokens) > 1 else f"joint{len(names)}")
            parents.append(stack[-1] if stack else -1)
            offsets.append(np.zeros(3))
            channels.append([])
        elif key == "End":
            pending_end = True
        elif key == "{":
            stack.append(-2 if pending_end else len(names) - 1)
            pending_end = False
        elif key == "}":
            if not stack:
                fail("unbalanced '}'")
            stack.pop()
        elif key == "OFFSET":
            if stack and stack[-1] >= 0:
                try:
                    offsets[stack[-1]] = np.array([float(t) for t in tokens[1:4]])
                except ValueError:
                    fail("OFFSET needs three numbers")
        elif key == "CHANNELS":
            if not stack or stack[-1] < 0:
                fail("CHANNELS outside a joint")
            channels[stack[-1]] = tokens[2:2 + int(tokens[1])]
        elif key == "MOTION":
            break
    # End Site braces push -2 so their OFFSET is skipped and their children are never joints
    parents = [p if p >= 0 else -1 for p in parents]
    if not names:
        raise BVHError(f"{path}: no joints in the HIERARCHY section")
    try:
        n_frames = int(lines[i].split(":")[1])
        frame_time = float(lines[i + 1].split(":")[1])
    except (IndexError, ValueError):
        raise BVHError(f"{path}: the MOTION section needs 'Frames:' and 'Frame Time:' lines")
    n_channels = sum(len(c) for c in channels)
    rows = [r.split() for r in lines[i + 2:i + 2 + n_frames] if r.strip()]
    try:
        motion = np.array(rows, dtype=np.float64)
    except ValueError:
        raise BVHError(f"{path}: the motion rows are not all numbers of the same length")
    if motion.ndim != 2 or motion.shape != (n_frames, n_channels):
        raise BVHError(f"{path}: expected {n_frames} frames of {n_channels} channels, found {motion.shape}")
    return BVH(str(path), names, np.asarray(parents), np.asarray(offsets), channels, frame_time, motion)
