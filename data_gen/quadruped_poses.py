"""Poses of the quadruped skeleton (``data_gen.quadrupeds``): joint limits, motions, random poses.

As for humans (``data_gen.poses``), a pose is one XYZ Euler rotation per joint, in degrees, in the
joint's world-aligned rest frame (the standing animal: x = its left, y = up, z = forward), and
right-side angles are the mirror image (x, -y, -z) of the left ones. Signs, read off the rest pose:

* a leg's ``*_upper`` x < 0 swings it forward, z > 0 spreads it outward; ``*_lower`` and
  ``*_foot`` x > 0 fold the rest of the leg backward, x < 0 forward;
* ``pelvis`` / ``spine`` / ``chest`` x < 0 lift what is in front of them (a rear-up), x > 0
  lower it; y turns left (> 0) or right;
* ``neck`` / ``head`` x < 0 raise the head, y > 0 turns it to the animal's left; ``jaw`` x > 0 opens;
* ``tail*`` x > 0 raise the tail, y wags it.

The module offers what ``data_gen.poses`` offers for humans, under the same names (``JOINT_NAMES``,
``JOINT_LIMITS``, ``MOTIONS``, ``make_clip``, ``clip_seeds``, ``random_pose``, ``mirror_pose``), so
the training code takes either module as the category's pose library.

Motions: the three gaits (walk: four beats, one leg after another; trot: diagonal pairs together;
gallop: the front pair then the hind pair, with the back flexing), sit, lie down, jump, head
turns and tail motion; each clip gets a little per-clip style on the back, neck and tail.
"""

from __future__ import annotations

import numpy as np

from data_gen.poses import Clip, build_limits, clip_seeds, mirror_euler  # noqa: F401  (clip_seeds: the same seed ranges)
from data_gen.quadrupeds import QUADRUPED_JOINT_NAMES as JOINT_NAMES
from zpt_lib.parts import QUADRUPED_LEGS as _LEGS

J = len(JOINT_NAMES)
_I = {n: i for i, n in enumerate(JOINT_NAMES)}

# (x range, y range, z range) in degrees; left side and centre. The jaw only opens.
_LIMITS_LEFT_AND_CENTRE = {
    "pelvis": ((-45, 25), (-20, 20), (-15, 15)),
    "spine": ((-25, 25), (-20, 20), (-15, 15)),
    "chest": ((-25, 25), (-20, 20), (-15, 15)),
    "neck": ((-60, 50), (-50, 50), (-25, 25)),
    "head": ((-40, 45), (-45, 45), (-25, 25)),
    "jaw": ((0, 35), (0, 0), (0, 0)),
    "tail1": ((-40, 70), (-50, 50), (-10, 10)),
    "tail2": ((-40, 60), (-45, 45), (-10, 10)),
    "tail3": ((-40, 60), (-45, 45), (-10, 10)),
    "front_left_upper": ((-75, 65), (-10, 10), (-15, 30)),
    "front_left_lower": ((-40, 130), (-5, 5), (-5, 5)),
    "front_left_foot": ((-40, 100), (-5, 5), (-10, 10)),
    "back_left_upper": ((-90, 60), (-10, 10), (-15, 30)),
    "back_left_lower": ((-40, 140), (-5, 5), (-5, 5)),
    "back_left_foot": ((-110, 40), (-5, 5), (-10, 10)),
}


def _mirror_name(name: str) -> str:
    return name.replace("_left_", "_right_") if "_left_" in name else name.replace("_right_", "_left_")


#: (J, 3, 2) limits in degrees: [joint, axis, (min, max)].
JOINT_LIMITS = build_limits(JOINT_NAMES, _LIMITS_LEFT_AND_CENTRE, _mirror_name)


def clamp_to_limits(euler: np.ndarray) -> np.ndarray:
    """Clip Euler angles (..., J, 3) in degrees to :data:`JOINT_LIMITS`."""
    return np.clip(euler, JOINT_LIMITS[..., 0], JOINT_LIMITS[..., 1])


def within_limits(euler: np.ndarray, tol: float = 1e-6) -> bool:
    lo, hi = JOINT_LIMITS[..., 0], JOINT_LIMITS[..., 1]
    return bool(np.all(euler >= lo - tol) and np.all(euler <= hi + tol))


class _Pose:
    """Helper to write motions joint by joint; ``leg`` writes the same angles on one leg of a
    pair and their mirror image on its twin."""

    def __init__(self, t: int):
        self.euler = np.zeros((t, J, 3))

    def set(self, name, x=0.0, y=0.0, z=0.0):
        self.euler[:, _I[name]] += np.stack(np.broadcast_arrays(x, y, z, subok=True), -1)
        return self

    def leg(self, name, x=0.0, y=0.0, z=0.0):
        self.set(name, x, y, z)
        m = mirror_euler(np.stack(np.broadcast_arrays(x, y, z, subok=True), -1))
        return self.set(_mirror_name(name), m[..., 0], m[..., 1], m[..., 2])


#: the phase offsets (share of a stride) of each leg (zpt_lib.parts.QUADRUPED_LEGS order) in each gait
_GAIT_PHASES = {"walk": (0.25, 0.75, 0.0, 0.5), "trot": (0.0, 0.5, 0.5, 0.0), "gallop": (0.0, 0.1, 0.5, 0.6)}


def _stride(p: _Pose, phase, gait: str, swing: float, lift: float):
    """Each leg swings forward and back (upper x) and folds while it is carried forward (lower,
    foot), shifted by its gait phase."""
    for leg, shift in zip(_LEGS, _GAIT_PHASES[gait]):
        s = 2 * np.pi * (phase + shift)
        fold = lift * np.clip(np.cos(s), 0, None)  # folded in the half of the stride it moves forward
        p.set(f"{leg}_upper", x=-swing * np.sin(s))  # x reads the same on both sides: no mirroring
        front = leg.startswith("front")
        p.set(f"{leg}_lower", x=fold if front else 0.3 * fold)
        p.set(f"{leg}_foot", x=0.6 * fold if front else -0.5 * fold)


def walk(phase, r):
    p = _Pose(len(phase))
    _stride(p, 2 * phase, "walk", r.uniform(15, 22), r.uniform(30, 45))
    p.set("neck", x=3 * np.sin(4 * np.pi * phase)).set("tail1", y=8 * np.sin(2 * np.pi * phase))
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = 0.005 * np.cos(8 * np.pi * phase)
    return p.euler, offset


def trot(phase, r):
    p = _Pose(len(phase))
    _stride(p, 2 * phase, "trot", r.uniform(20, 30), r.uniform(45, 65))
    p.set("neck", x=-5 + 4 * np.sin(8 * np.pi * phase)).set("tail1", x=10, y=10 * np.sin(4 * np.pi * phase))
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = 0.012 * np.cos(8 * np.pi * phase)
    return p.euler, offset


def gallop(phase, r):
    p = _Pose(len(phase))
    _stride(p, 2 * phase, "gallop", r.uniform(35, 50), r.uniform(60, 90))
    flex = r.uniform(8, 15) * np.sin(4 * np.pi * phase)  # the back bends and stretches each stride
    p.set("spine", x=flex).set("chest", x=-0.5 * flex).set("neck", x=-10 + 0.8 * flex)
    p.set("tail1", x=25).set("tail2", x=10 * np.sin(4 * np.pi * phase))
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = 0.04 * np.clip(np.sin(4 * np.pi * phase), 0, None)
    return p.euler, offset


def _bump(phase, start, end):
    """Smooth 0 -> 1 -> 0 over [start, end] of the phase."""
    x = np.clip((phase - start) / (end - start), 0, 1)
    return np.sin(np.pi * x) ** 2


def _ramp(phase, start, end):
    """Smooth 0 -> 1 over [start, end], then held."""
    x = np.clip((phase - start) / (end - start), 0, 1)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def sit(phase, r):
    """Haunches down, front legs straight: the back pitches up and the hind legs fold under."""
    p = _Pose(len(phase))
    k = _ramp(phase, 0.1, 0.6)
    pitch = r.uniform(20, 28)
    p.set("pelvis", x=-pitch * k)
    p.leg("front_left_upper", x=pitch * k)  # front legs kept vertical under the lifted chest
    p.leg("back_left_upper", x=-r.uniform(40, 60) * k).leg("back_left_lower", x=r.uniform(90, 120) * k)
    p.leg("back_left_foot", x=-r.uniform(60, 90) * k)
    p.set("neck", x=(pitch - 10) * k).set("tail1", x=-20 * k)
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = -0.2 * k  # the haunches go down about as much as the chest goes up
    return p.euler, offset


def lie_down(phase, r):
    """All four legs fold under the body, which sinks to the ground; the head stays up."""
    p = _Pose(len(phase))
    k = _ramp(phase, 0.1, 0.7)
    p.leg("front_left_upper", x=-r.uniform(30, 50) * k).leg("front_left_lower", x=r.uniform(100, 125) * k)
    p.leg("front_left_foot", x=r.uniform(40, 70) * k)
    p.leg("back_left_upper", x=-r.uniform(50, 70) * k).leg("back_left_lower", x=r.uniform(110, 135) * k)
    p.leg("back_left_foot", x=-r.uniform(60, 90) * k)
    p.set("neck", x=-10 * k).set("tail1", x=-15 * k, y=25 * k)
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = -r.uniform(0.3, 0.4) * k
    return p.euler, offset


def jump(phase, r):
    """A crouch, a leap (front legs reach forward, hind legs push back) and a landing."""
    p = _Pose(len(phase))
    crouch, air = _bump(phase, 0.05, 0.4), _bump(phase, 0.3, 0.8)
    for leg, sign in (("front_left", 1), ("back_left", -1)):
        p.leg(f"{leg}_upper", x=-sign * r.uniform(40, 60) * air + 15 * crouch)
        p.leg(f"{leg}_lower", x=r.uniform(30, 50) * (crouch + 0.5 * air))
    p.set("spine", x=10 * crouch - 15 * air).set("neck", x=-20 * air).set("tail1", x=30 * air)
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = r.uniform(0.15, 0.25) * air - 0.05 * crouch
    return p.euler, offset


def head_turn(phase, r):
    """Standing: the head looks left and right, up and down."""
    p = _Pose(len(phase))
    s = 2 * np.pi * phase
    p.set("neck", x=-r.uniform(0, 20) * np.sin(2 * s), y=r.uniform(25, 45) * np.sin(s))
    p.set("head", x=r.uniform(0, 20) * np.sin(3 * s), y=r.uniform(10, 30) * np.sin(s + 0.3))
    p.set("jaw", x=15 * _bump(phase, 0.4, 0.6))
    return p.euler, np.zeros((len(phase), 3))


def tail_motion(phase, r):
    """Standing: the tail wags, each joint a little later than the one before, and rises."""
    p = _Pose(len(phase))
    s = 2 * np.pi * r.integers(2, 5) * phase
    amp = r.uniform(20, 40)
    p.set("tail1", x=r.uniform(0, 40) * _bump(phase, 0.2, 0.8), y=amp * np.sin(s))
    p.set("tail2", y=0.8 * amp * np.sin(s - 0.7)).set("tail3", y=0.6 * amp * np.sin(s - 1.4))
    p.set("head", y=5 * np.sin(s / 2))
    return p.euler, np.zeros((len(phase), 3))


#: name -> generator ``f(phase (T,), rng) -> (euler (T, J, 3) degrees, root offset (T, 3))``.
MOTIONS = {f.__name__: f for f in (walk, trot, gallop, sit, lie_down, jump, head_turn, tail_motion)}


def make_clip(motion: str, seed: int, n_frames: int | None = None, fps: float = 30.0) -> Clip:
    """Generate a clip of ``motion`` from ``seed`` (deterministic); angles within the limits."""
    if motion not in MOTIONS:
        raise ValueError(f"unknown quadruped motion {motion!r}: choose from {', '.join(MOTIONS)}")
    rng = np.random.default_rng([seed, list(MOTIONS).index(motion), 4])
    n_frames = n_frames or int(rng.integers(60, 121))
    phase = np.arange(n_frames) / n_frames
    euler, offset = MOTIONS[motion](phase, rng)
    style = np.zeros((J, 3))
    for name in ("spine", "neck", "tail1"):
        style[_I[name]] = rng.normal(0, 3, size=3)
    return Clip(motion, seed, clamp_to_limits(euler + style).astype(np.float32), offset.astype(np.float32), fps)


def random_pose(rng: np.random.Generator, n: int = 1, spread: float = 0.5) -> np.ndarray:
    """Random poses (n, J, 3) in degrees: each angle drawn around the standing pose, ``spread``
    of the way to its limits (a Beta distribution keeps extremes rare)."""
    lo, hi = JOINT_LIMITS[..., 0], JOINT_LIMITS[..., 1]
    neutral = np.clip(0.0, lo, hi)
    target = lo + rng.beta(2.0, 2.0, size=(n, J, 3)) * (hi - lo)
    return clamp_to_limits(neutral + spread * (target - neutral)).astype(np.float32)


def mirror_pose(euler: np.ndarray) -> np.ndarray:
    """The left-right mirror image of poses (..., J, 3): swap each left joint with its right
    twin, then mirror the angles (x, -y, -z). Mirroring twice gives the pose back."""
    swap = [_I[_mirror_name(n)] for n in JOINT_NAMES]
    return mirror_euler(np.asarray(euler)[..., swap, :])
