"""Map any humanoid rig onto our body skeleton by its structure, the way an animator reads a rig.

Name tables cannot keep up with what artists call their bones (``Body`` for the hips, ``UpperLegL``,
``MidLeg.L``, a mech without arms), so the joints are found from the joint graph and the rest pose:

* the **pelvis** is the first joint, from the root down, where two mirrored chains hang down (the
  legs); the **spine** is the chain from it to the highest joint;
* the **arms** are the two mirrored side chains that branch off the spine (the longest pair);
* **left and right** come from the rest positions in the character's frame (left = up x forward,
  forward from the toes, else the file's +z), never from names;
* **segments** are assigned along each chain by where they sit on it (a knee halfway down the leg,
  an ankle near its bottom, an elbow halfway out the arm), so extra segments (a digitigrade
  ``MidLeg``, a second spine joint) fold into the chain and a missing one leaves ours following
  its parent;
* **IK, pole, target and control bones** are ignored; a detached foot bone (an IK rig's foot,
  parented to the root) is taken as the foot of the leg it sits under; fingers and twist bones
  are side branches the chains never walk into.

The name tables of :mod:`zpt_lib.retarget` are hints: where a named joint lies on the chain the
structure assigned, the name wins (so known rigs keep their exact mapping); where it does not (a
``Thumb.R`` on the left hand), the structure wins. The up axis is read from the skeleton too: the
mapping is tried with each of the six axes as up and the best-scoring kept (ties go to +y, the glTF
and BVH convention).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from zpt_lib.errors import ZptError

#: Bones no pose is read from: inverse-kinematics targets, pole vectors, controls (names are the
#: only evidence of what a bone is for; structure cannot tell a pole target from a prop).
IGNORED_WORDS = {"ik", "pole", "target", "ctrl", "control", "twist", "roll", "pt", "end"}


def is_ignored_bone(name: str) -> bool:
    """Whether a bone's name says it is an IK target, a pole, a control, a twist or an end bone (any case
    style: ``PoleTarget.L``, ``IK_foot``, ``ikFoot``, ``PT.R``, ``Head_end``)."""
    words = re.findall(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])|\d+", str(name).split("|")[-1].split(":")[-1])
    return any(w.lower() in IGNORED_WORDS for w in words)

#: Our chains and the joints they hold, in order (Anny's cmu_mb skeleton).
HUMAN_CHAINS = {
    "spine": ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"],
    **{f"{s.lower()}_leg": [f"{c}HipJoint", f"{s}UpLeg", f"{s}Leg", f"{s}Foot", f"{s}ToeBase"]
       for s, c in (("Left", "L"), ("Right", "R"))},
    **{f"{s.lower()}_arm": [f"{s}Shoulder", f"{s}Arm", f"{s}ForeArm", f"{s}Hand", f"{s}FingerBase",
                            f"{s}HandFinger1", f"{c}Thumb"] for s, c in (("Left", "L"), ("Right", "R"))},
}


#: Our quadruped chains (data_gen.quadrupeds' skeleton).
QUADRUPED_CHAINS = {
    "spine": ["pelvis", "spine", "chest"],
    "head": ["neck", "head"],
    "tail": ["tail1", "tail2", "tail3"],
    **{f"{leg}_leg": [f"{leg}_upper", f"{leg}_lower", f"{leg}_foot"]
       for leg in ("front_left", "front_right", "back_left", "back_right")},
}


class StructureError(ZptError):
    """A skeleton in which no pelvis with two legs could be found."""


@dataclass
class RigMap:
    """The mapping of a source skeleton onto ours, and how it was read."""

    mapping: dict  # our joint name -> source joint index
    chains: dict  # our chain name -> source joint indices along it (pelvis first for the spine)
    missing: list  # our chains the source does not have
    ignored: list  # source joint indices ignored (IK, pole, control, twist)
    up: np.ndarray  # the source's up axis (a signed coordinate axis), in its file frame
    left: np.ndarray  # its left axis
    forward: np.ndarray  # its forward axis
    source_names: list = field(default_factory=list)
    named: int = 0  # how many joints the name tables placed (on the chain the structure found)
    chain_table: dict = field(default_factory=lambda: HUMAN_CHAINS)  # our chains and their joints
    _positions: np.ndarray = field(default=None, repr=False)  # the rest positions it was read from

    @property
    def spine_tilt_degrees(self) -> float:
        """How far the pelvis-to-head line leans from upright: near 0 for a biped, near 90 for an animal."""
        spine = self.chains["spine"]
        d = self._positions[spine[-1]] - self._positions[spine[0]]
        if np.linalg.norm(d) == 0:
            return 0.0
        return float(np.degrees(np.arccos(np.clip(d @ self.up / np.linalg.norm(d), -1.0, 1.0))))

    @property
    def frame(self) -> np.ndarray:
        """The rotation (3, 3) taking the source's file frame to ours (x left, y up, z forward)."""
        return np.stack([self.left, self.up, self.forward])

    def describe(self) -> list[str]:
        """One line per chain: our joint <- theirs; then what is missing or ignored."""
        lines, width = [], max(len(c) for c in [*self.chain_table, "ignored"]) + 1
        for chain, ours in self.chain_table.items():
            if chain in self.missing:
                lines.append(f"{chain:{width}s}missing: that part of our skeleton stays at its rest")
                continue
            pairs = [f"{o} <- {self.source_names[self.mapping[o]]}" for o in ours if o in self.mapping]
            lines.append(f"{chain:{width}s}" + ", ".join(pairs))
        if self.ignored:
            lines.append(f"{'ignored':{width}s}" + ", ".join(self.source_names[i] for i in self.ignored))
        if self.chain_table is HUMAN_CHAINS and self.spine_tilt_degrees > 60:
            lines.append(f"warning: its spine lies {self.spine_tilt_degrees:.0f} degrees from upright, as a four-legged "
                         "animal's does: with --category quadruped it is read as one")
        return lines


def snap_to_axis(v, exclude=None) -> np.ndarray:
    """The signed coordinate axis nearest to ``v`` (files are authored axis-aligned), never along ``exclude``."""
    scores = np.abs(np.asarray(v, float))
    if exclude is not None:
        scores[int(np.argmax(np.abs(exclude)))] = -1
    k = int(np.argmax(scores))
    out = np.zeros(3)
    out[k] = 1.0 if v[k] >= 0 else -1.0
    return out


def non_deforming_branches(parents, deforming) -> set:
    """Joints heading a side branch that moves no vertex (``deforming`` (S,) bool: the joint has skin
    weights): a held prop's bone (a gun), a camera or a helper. A branch counts only where its
    parent has another child that does deform, so a chain's own weightless end joint (a head's
    top, a toe's tip) is kept: it still gives its parent's bone a direction."""
    parents = np.asarray(parents)
    moves = np.asarray(deforming, bool).copy()
    for j in sorted(range(len(parents)), key=lambda k: -_depth(parents, k)):  # children before parents
        if parents[j] >= 0 and moves[j]:
            moves[parents[j]] = True
    out = set()
    for j, p in enumerate(parents):
        if p >= 0 and not moves[j] and any(moves[c] for c in np.flatnonzero(parents == p)):
            out.add(j)
    return out


def _depth(parents, j):
    d = 0
    while parents[j] >= 0:
        j, d = parents[j], d + 1
    return d


def _skipped(names, parents, deforming) -> set:
    """Bones no pose is read from: named as IK, pole or control bones, and weightless side branches."""
    skip = {k for k, n in enumerate(names) if is_ignored_bone(n)}
    if deforming is not None:
        skip |= non_deforming_branches(parents, deforming)
    return skip


class _Tree:
    def __init__(self, parents, positions, skip):
        self.parents = np.asarray(parents)
        self.pos = np.asarray(positions, np.float64)
        self.skip = skip
        self.children = [[] for _ in self.parents]
        for j, p in enumerate(self.parents):
            if p >= 0:
                self.children[p].append(j)

    def kids(self, j):
        return [c for c in self.children[j] if c not in self.skip]

    def subtree(self, j):
        out, stack = [], [j]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(self.kids(k))
        return out

    def path(self, top, bottom):
        """Joints from ``top`` down to its descendant ``bottom``, both included."""
        out = [bottom]
        while out[-1] != top:
            out.append(int(self.parents[out[-1]]))
        return out[::-1]

    def bfs(self):
        order = [j for j, p in enumerate(self.parents) if p < 0 and j not in self.skip]
        for j in order:
            order.extend(self.kids(j))
        return order


def _chain_down(tree, start):
    """The longest chain (by bone length) from ``start`` to a leaf: a leg's hip to its toe."""
    best = {}
    for k in reversed(tree.subtree(start)):  # children before parents
        tails = [(best[c][0] + np.linalg.norm(tree.pos[c] - tree.pos[k]), c) for c in tree.kids(k)]
        best[k] = max(tails) if tails else (0.0, None)
    chain = [start]
    while best[chain[-1]][1] is not None:
        chain.append(best[chain[-1]][1])
    return chain


def _attach_detached_feet(tree, v, chains, up):
    """IK rigs keep the feet outside the leg chains (parented to the root). Give each bone outside
    ``v``'s subtree that sits below a chain's end (within 45 degrees of straight down) to the chain
    whose end is nearest to it, one foot per chain."""
    inside = set(tree.subtree(v))
    ancestors, p = set(), int(tree.parents[v])
    while p >= 0:
        ancestors.add(p)
        p = int(tree.parents[p])
    claims = {}
    for k in range(len(tree.parents)):
        if k in inside or k in ancestors or k in tree.skip:
            continue
        best = None
        for i, chain in enumerate(chains):
            offset = tree.pos[k] - tree.pos[chain[-1]]
            drop = -(offset @ up)
            across = np.linalg.norm(offset + drop * up)
            distance = np.linalg.norm(offset)
            if drop > 0 and across < drop and (best is None or distance < best[0]):
                best = (distance, i)
        if best is not None and (best[1] not in claims or best[0] < claims[best[1]][0]):
            claims[best[1]] = (best[0], k)
    return [chain + [claims[i][1]] if i in claims else chain for i, chain in enumerate(chains)]


def _length(tree, chain):
    return float(np.linalg.norm(np.diff(tree.pos[chain], axis=0), axis=1).sum())


def _mirrored(tree, a, b, up, min_length):
    """Whether chains ``a`` and ``b`` (joint lists) are a left-right pair: similar lengths, and ends on
    opposite sides of the point between their starts."""
    la, lb = _length(tree, a), _length(tree, b)
    if min(la, lb) < min_length or min(la, lb) < 0.6 * max(la, lb):
        return False
    mid = 0.5 * (tree.pos[a[0]] + tree.pos[b[0]])
    ea, eb = tree.pos[a[-1]] - mid, tree.pos[b[-1]] - mid
    flat_a, flat_b = ea - (ea @ up) * up, eb - (eb @ up) * up
    apart = flat_a - flat_b
    # the point between the starts lies between the ends along the line joining them, seen from above
    # (feet whose toes point forward are still on opposite sides of the hips)
    return float(flat_a @ apart) > 0 and float(flat_b @ -apart) > 0 and np.linalg.norm(apart) > 0.1 * max(la, lb)


def _size(tree):
    """The skeleton's largest extent: thresholds are fractions of it, whatever the up axis tried."""
    return float(np.ptp(tree.pos, axis=0).max()) + 1e-9


def _find_legs(tree, up):
    h = tree.pos @ up
    height = _size(tree)
    for v in tree.bfs():
        kids = tree.kids(v)
        if len(kids) < 2:
            continue
        chains = _attach_detached_feet(tree, v, [_chain_down(tree, c) for c in kids], up)
        down = [c for c in chains if h[c[0]] - h[c[-1]] > 0.15 * height]
        pairs = [(a, b) for i, a in enumerate(down) for b in down[i + 1:] if _mirrored(tree, a, b, up, 0.15 * height)]
        if pairs:  # the pair that reaches lowest: legs, not arms hanging in an A-pose
            a, b = min(pairs, key=lambda p: max(h[p[0][-1]], h[p[1][-1]]))
            return v, a, b
    return None


def _spine(tree, branch, legs, up):
    """The chain from the pelvis to the highest joint not in a leg (the head at its top). The legs
    branch off ``branch``; the pelvis is the joint of the chain nearest to the height of the hip
    sockets (a root on the ground that the legs hang from is not the pelvis)."""
    h = tree.pos @ up
    in_legs = set(legs[0]) | set(legs[1])
    candidates = [k for k in tree.subtree(branch) if k not in in_legs]
    top = max(candidates, key=lambda k: h[k])
    if h[top] <= h[branch]:
        return [branch]
    path = tree.path(branch, top)
    hips = 0.5 * (h[legs[0][0]] + h[legs[1][0]])
    if abs(h[branch] - hips) < 0.25 * _length(tree, legs[0]):
        return path
    start = min(range(len(path) - 1), key=lambda i: abs(h[path[i]] - hips))
    return path[start:]


def _find_arms(tree, spine, legs, up, height):
    """The longest mirrored pair of side chains branching off the spine (each to its farthest joint)."""
    taken = set(spine) | set(legs[0]) | set(legs[1])
    best = None
    for u in spine:
        sides = []
        for c in tree.kids(u):
            if c in taken:
                continue
            sub = tree.subtree(c)
            far = max(sub, key=lambda k: np.linalg.norm(tree.pos[k] - tree.pos[u]))
            sides.append(tree.path(c, far))
        for i, a in enumerate(sides):
            for b in sides[i + 1:]:
                if _mirrored(tree, a, b, up, 0.15 * height):
                    reach = np.linalg.norm(tree.pos[a[-1]] - tree.pos[b[-1]])
                    if best is None or reach > best[0]:
                        best = (reach, u, a, b)
    return None if best is None else best[1:]


def _nearest(fractions, target, allowed):
    """Index (into ``fractions``) of the allowed entry nearest to ``target``; None when none is allowed."""
    options = list(allowed)
    return min(options, key=lambda i: abs(fractions[i] - target)) if options else None


def _leg_segments(tree, chain, up) -> dict:
    """The roles of a leg chain's joints, by height: {"hip": a hip bone, "upper": the socket, "lower": the
    knee halfway down, "foot": the ankle near the bottom, "toe"}; extra segments fold in between."""
    h = tree.pos[chain] @ up
    t = (h[0] - h) / max(h[0] - h.min(), 1e-9)  # 0 at the top of the chain, 1 at its lowest joint
    socket = 0
    while socket + 1 < len(chain) and t[socket + 1] <= 0.2:  # the top run of the chain: a hip bone, the socket
        socket += 1
    out = {"upper": chain[socket]}
    if socket > 0:
        out["hip"] = chain[0]
    knee = _nearest(t, 0.5, range(socket + 1, len(chain)))
    if knee is None:
        return out
    out["lower"] = chain[knee]
    ankle = next((i for i in range(knee + 1, len(chain)) if t[i] >= 0.8), None)
    if ankle is not None:
        out["foot"] = chain[ankle]
        if ankle + 1 < len(chain):
            out["toe"] = chain[ankle + 1]
    return out


def _assign_leg(tree, chain, up, side):
    """Our human leg joints along a source leg chain."""
    ours = {"hip": f"{side[0]}HipJoint", "upper": f"{side}UpLeg", "lower": f"{side}Leg", "foot": f"{side}Foot",
            "toe": f"{side}ToeBase"}
    return {ours[role]: j for role, j in _leg_segments(tree, chain, up).items()}


def _assign_arm(tree, chain, side):
    """Our arm joints along a source arm chain: the upper arm and the forearm are the two long
    consecutive bones (the later pair on a tie: a collar comes first); before them the collar,
    after them the hand."""
    steps = np.linalg.norm(np.diff(tree.pos[chain], axis=0), axis=1)
    if len(steps) < 2:
        return {f"{side}Arm": chain[0]}
    pair = [min(steps[i], steps[i + 1]) for i in range(len(steps) - 1)]
    k = max(i for i, v in enumerate(pair) if v >= 0.9 * max(pair))
    out = {f"{side}Arm": chain[k], f"{side}ForeArm": chain[k + 1], f"{side}Hand": chain[k + 2]}
    if k > 0:
        out[f"{side}Shoulder"] = chain[k - 1]
    return out


def _assign_spine(tree, spine, chest):
    """Hips at the pelvis, Spine1 where the arms branch (or 3/4 up), Head at the top, the rest between."""
    out = {"Hips": spine[0]}
    if len(spine) == 1:
        return out
    out["Head"] = spine[-1]
    c = spine.index(chest) if chest in spine else max(1, round(0.75 * (len(spine) - 1)))
    if 0 < c < len(spine) - 1:
        out["Spine1"] = spine[c]
    lower = spine[1:c]
    if lower:
        out["LowerBack"] = lower[0]
        if len(lower) > 1:
            out["Spine"] = lower[-1]
    neck = spine[c + 1:-1]
    if neck:
        out["Neck"] = neck[0]
        if len(neck) > 1:
            out["Neck1"] = neck[-1]
    return out


def _forward(tree, legs, up):
    """The character's forward: where its toes point from its ankles, else the file's +z."""
    votes = np.zeros(3)
    for chain in legs:
        if len(chain) >= 3:
            d = tree.pos[chain[-1]] - tree.pos[chain[-2]]
            flat = d - (d @ up) * up
            if np.linalg.norm(flat) > abs(d @ up):  # a foot (ankle to toe) lies flat; a shin does not
                votes += flat
    height = np.ptp(tree.pos @ up) + 1e-9
    if np.linalg.norm(votes) > 0.02 * height:
        return snap_to_axis(votes)
    for guess in (np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0])):
        if abs(guess @ up) < 0.5:
            return guess
    raise AssertionError("unreachable")


def _read(tree, names, up):
    """Map with a given up axis; None when no pelvis with two legs hangs that way."""
    height = _size(tree)
    found = _find_legs(tree, up)
    if found is None:
        return None
    pelvis, a, b = found
    spine = _spine(tree, pelvis, (a, b), up)
    arms = _find_arms(tree, spine, (a, b), up, height)
    forward = _forward(tree, (a, b), up)
    left = snap_to_axis(np.cross(up, forward))
    if (tree.pos[a[-1]] - tree.pos[b[-1]]) @ left < 0:
        a, b = b, a
    chains = {"spine": spine, "left_leg": a, "right_leg": b}
    mapping = {**_assign_spine(tree, spine, arms[0] if arms else None),
               **_assign_leg(tree, a, up, "Left"), **_assign_leg(tree, b, up, "Right")}
    if arms:
        u, la, ra = arms
        if (tree.pos[la[-1]] - tree.pos[ra[-1]]) @ left < 0:
            la, ra = ra, la
        chains.update(left_arm=la, right_arm=ra)
        mapping.update({**_assign_arm(tree, la, "Left"), **_assign_arm(tree, ra, "Right")})
    score = len(mapping) + 2 * bool(arms)
    return score, RigMap(mapping, chains, [c for c in HUMAN_CHAINS if c not in chains], sorted(tree.skip),
                         up, left, forward, list(names), _positions=tree.pos)


#: Up axes tried when none is given, +y first: it wins ties (the glTF and BVH convention).
CANDIDATE_UPS = [np.eye(3)[1], -np.eye(3)[1], np.eye(3)[2], -np.eye(3)[2], np.eye(3)[0], -np.eye(3)[0]]


def _best_reading(read, up=None):
    """The best-scoring ``read(axis) -> (score, RigMap) | None`` over the candidate up axes (or ``up``)."""
    best = None
    for axis in [np.asarray(up, float)] if up is not None else CANDIDATE_UPS:
        reading = read(axis)
        if reading is not None and (best is None or reading[0] > best[0]):
            best = reading
    return best


def _apply_names(rig: RigMap, tree, name_mapping: dict) -> RigMap:
    """Let the name tables place a joint where the named source joint lies on the chain the structure
    found (a limb: anywhere in the limb's subtree, so fingers and thumbs too); the structure's own
    claim on that source joint gives way."""
    owner = {o: chain for chain, ours in rig.chain_table.items() for o in ours}
    placed = {}
    for ours, src in name_mapping.items():
        chain = owner.get(ours)
        if not rig.chains.get(chain):  # a chain the structure did not find
            continue
        members = rig.chains[chain] if chain == "spine" else tree.subtree(rig.chains[chain][0]) + rig.chains[chain]
        if src in members:
            placed[ours] = src
    for ours, src in list(rig.mapping.items()):
        if ours not in placed and src in placed.values():
            del rig.mapping[ours]
    rig.mapping.update(placed)
    rig.named = len(placed)
    return rig


def map_human_rig(names, parents, rest_positions, name_mapping: dict | None = None, up=None,
                  deforming=None) -> RigMap:
    """Read a humanoid rig (joint names, parent indices, rest world positions (S, 3) in its file frame).

    ``name_mapping`` ({our joint: source index}, from the name tables) gives hints; ``up`` fixes the
    up axis (default: the one of the six axes the skeleton reads best with, +y on a tie);
    ``deforming`` (S,) bool, when known (a skinned file), says which joints move vertices: weightless
    side branches (props, helpers) are ignored. Raises :class:`StructureError` when no pelvis with two
    legs is found with any up axis.
    """
    tree = _Tree(parents, rest_positions, _skipped(names, parents, deforming))
    best = _best_reading(lambda axis: _read(tree, names, axis), up)
    if best is None:
        raise StructureError("no pelvis with two legs hanging from it was found in the skeleton "
                             f"({len(names)} joints: {', '.join(map(str, names[:8]))}{', ...' if len(names) > 8 else ''})")
    rig = best[1]
    return _apply_names(rig, tree, name_mapping) if name_mapping else rig


# ---------------------------------------------------------------------------------------------
# Four-legged rigs: four legs, a level spine, the head at its higher end, the tail at the other
# ---------------------------------------------------------------------------------------------

QUADRUPED_LEG_NAMES = ("front_left", "front_right", "back_left", "back_right")


def _leg_pair_below(tree, start, exclude, up):
    """The first joint (from ``start`` down) where a second mirrored pair of legs hangs, outside ``exclude``."""
    size = _size(tree)
    h = tree.pos @ up
    order = [k for k in tree.kids(start) if k not in exclude]
    for j in order:
        order.extend(k for k in tree.kids(j) if k not in exclude)
    for u in order:
        kids = [k for k in tree.kids(u) if k not in exclude]
        chains = _attach_detached_feet(tree, u, [_chain_down(tree, c) for c in kids], up)
        down = [c for c in chains if h[c[0]] - h[c[-1]] > 0.15 * size]
        pairs = [(a, b) for i, a in enumerate(down) for b in down[i + 1:] if _mirrored(tree, a, b, up, 0.1 * size)]
        if pairs:
            a, b = min(pairs, key=lambda p: max(h[p[0][-1]], h[p[1][-1]]))
            return u, a, b
    return None


def _single_path(tree, start):
    """From ``start`` down while each joint has one child: a tail, or a neck up to where the head branches."""
    path = [start]
    while len(tree.kids(path[-1])) == 1:
        path.append(tree.kids(path[-1])[0])
    return path


def _away(tree, node, exclude):
    """The single-child path from ``node``'s child outside ``exclude`` whose subtree is largest (None if none)."""
    kids = [k for k in tree.kids(node) if k not in exclude]
    return _single_path(tree, max(kids, key=lambda k: len(tree.subtree(k)))) if kids else []


def _read_quadruped(tree, up):
    first = _find_legs(tree, up)
    if first is None:
        return None
    v, a, b = first
    second = _leg_pair_below(tree, v, set(a) | set(b), up)
    if second is None:
        return None
    u, c, d = second
    along = tree.pos[u] - tree.pos[v]
    if abs(along @ up) > 0.7 * np.linalg.norm(along):  # an upright spine: a biped with its arms hanging down
        return None
    spine = tree.path(v, u)
    taken = set(a) | set(b) | set(c) | set(d) | set(spine)
    beyond_u, beyond_v = _away(tree, u, taken), _away(tree, v, taken)
    h = tree.pos @ up

    def top(chain):  # the highest joint at or below the path's start: the head's end is held higher
        return max((h[k] for k in tree.subtree(chain[0])), default=-np.inf) if chain else -np.inf

    if top(beyond_v) > top(beyond_u):  # the head is on the side the tree is rooted at: swap the roles
        v, u, a, b, c, d, beyond_u, beyond_v = u, v, c, d, a, b, beyond_v, beyond_u
        spine = spine[::-1]
    head, tail = beyond_u, beyond_v
    forward = snap_to_axis(tree.pos[u] - tree.pos[v] - ((tree.pos[u] - tree.pos[v]) @ up) * up)
    left = snap_to_axis(np.cross(up, forward))
    mapping = {"pelvis": v, "chest": u}
    if len(spine) > 2:
        mapping["spine"] = spine[len(spine) // 2]
    if head:  # the neck runs up to where the head branches (ears, jaw) or ends
        mapping["head"] = head[-1]
        if len(head) > 1:
            mapping["neck"] = head[(len(head) - 1) // 2]
    if tail:
        mapping.update(tail1=tail[0], tail2=tail[len(tail) // 2], tail3=tail[-1])
    chains = {"spine": spine, "head": head, "tail": tail}
    for (x, y), end in (((c, d), "front"), ((a, b), "back")):
        if (tree.pos[x[-1]] - tree.pos[y[-1]]) @ left < 0:
            x, y = y, x
        for chain, side in ((x, "left"), (y, "right")):
            mapping.update({f"{end}_{side}_{role}": j for role, j in _leg_segments(tree, chain, up).items()
                            if role in ("upper", "lower", "foot")})
            chains[f"{end}_{side}_leg"] = chain
    missing = [n for n in ("head", "tail") if not chains[n]]
    return len(mapping), RigMap(mapping, chains, missing, sorted(tree.skip), up, left, forward, [],
                                chain_table=QUADRUPED_CHAINS, _positions=tree.pos)


def map_quadruped_rig(names, parents, rest_positions, name_mapping: dict | None = None, up=None,
                      deforming=None) -> RigMap:
    """Read a four-legged rig by its structure: the back legs are the first mirrored pair hanging down,
    the front legs the next one along the spine, the head at the higher of the two spine ends, the tail
    at the other. ``name_mapping``, ``up`` and ``deforming`` as in :func:`map_human_rig`. Raises
    :class:`StructureError`."""
    tree = _Tree(parents, rest_positions, _skipped(names, parents, deforming))
    best = _best_reading(lambda axis: _read_quadruped(tree, axis), up)
    if best is None:
        raise StructureError(f"no two pairs of legs on a level spine were found in the skeleton ({len(names)} joints: "
                             f"{', '.join(map(str, names[:8]))}{', ...' if len(names) > 8 else ''})")
    rig = best[1]
    rig.source_names = list(names)
    return _apply_names(rig, tree, name_mapping) if name_mapping else rig
