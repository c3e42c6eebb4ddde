"""Poses of the body skeleton: joint limits, a procedural motion library, random poses.

A pose is one rotation per joint of Anny's 31-bone CMU rig, written as XYZ Euler angles in
degrees in the joint's world-aligned rest frame (the T-pose; see ``zpt_lib.skeleton``). Our
frame: x = the character's left, y = up, z = forward. Signs, for the left side:

* hip (``LeftUpLeg``) x < 0 swings the leg forward, z > 0 spreads it outward;
* knee (``LeftLeg``) x > 0 bends it; spine joints x > 0 bend forward;
* shoulder (``LeftArm``) z > 0 raises the arm, z < 0 lowers it, y < 0 swings it forward,
  x twists it about its own axis; elbow (``LeftForeArm``) y < 0 bends it.

Right-side limits and motions are the mirror image (x, -y, -z) of the left ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Anny cmu_mb bone names, in Anny's order (parents first).
JOINT_NAMES = [
    "Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LowerBack", "Spine",
    "Spine1", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LThumb", "LeftFingerBase",
    "LeftHandFinger1", "Neck", "Neck1", "Head", "RightShoulder", "RightArm", "RightForeArm",
    "RightHand", "RThumb", "RightFingerBase", "RightHandFinger1", "RHipJoint", "RightUpLeg",
    "RightLeg", "RightFoot", "RightToeBase",
]
J = len(JOINT_NAMES)

# (x range, y range, z range) in degrees; left side and centre. Joints absent here are fixed.
_LIMITS_LEFT_AND_CENTRE = {
    "Hips": ((-30, 30), (-45, 45), (-20, 20)),
    "LeftUpLeg": ((-120, 30), (-40, 40), (-25, 60)),
    "LeftLeg": ((0, 145), (-5, 5), (-5, 5)),
    "LeftFoot": ((-40, 35), (-20, 20), (-20, 20)),
    "LeftToeBase": ((-40, 25), (0, 0), (0, 0)),
    "LowerBack": ((-20, 45), (-25, 25), (-20, 20)),
    "Spine": ((-15, 35), (-25, 25), (-20, 20)),
    "Spine1": ((-15, 35), (-25, 25), (-20, 20)),
    "Neck": ((-30, 40), (-35, 35), (-25, 25)),
    "Neck1": ((-20, 30), (-25, 25), (-20, 20)),
    "Head": ((-30, 35), (-50, 50), (-30, 30)),
    "LeftShoulder": ((-15, 15), (-20, 20), (-15, 30)),
    "LeftArm": ((-100, 100), (-110, 45), (-90, 95)),
    "LeftForeArm": ((-80, 80), (-150, 0), (-5, 5)),
    "LeftHand": ((-40, 40), (-30, 30), (-70, 70)),
    "LThumb": ((-20, 20), (-30, 20), (-20, 20)),
    "LeftFingerBase": ((0, 0), (-10, 10), (-60, 10)),
    "LeftHandFinger1": ((0, 0), (0, 0), (-80, 5)),
}


def _mirror_name(name: str) -> str:
    for a, b in (("Left", "Right"), ("LThumb", "RThumb"), ("LHip", "RHip")):
        if name.startswith(a):
            return b + name[len(a):]
    return name


def mirror_euler(euler: np.ndarray) -> np.ndarray:
    """Mirror Euler angles (..., 3) across the body's sagittal plane: (x, -y, -z)."""
    return np.asarray(euler) * np.array([1.0, -1.0, -1.0])


def build_limits(joint_names, left_and_centre: dict, mirror_name) -> np.ndarray:
    """(J, 3, 2) limits from the left-side and centre joints' ranges; each left joint's right
    twin (``mirror_name``) gets the mirror image (x, -y, -z); joints not listed are fixed."""
    limits = np.zeros((len(joint_names), 3, 2))
    for name, ranges in left_and_centre.items():
        r = np.asarray(ranges, dtype=float)
        limits[joint_names.index(name)] = r
        mirrored = mirror_name(name)
        if mirrored != name:
            limits[joint_names.index(mirrored)] = np.sort(r * np.array([[1.0], [-1.0], [-1.0]]), axis=1)
    return limits


#: (J, 3, 2) anatomical limits in degrees: [joint, axis, (min, max)].
JOINT_LIMITS = build_limits(JOINT_NAMES, _LIMITS_LEFT_AND_CENTRE, _mirror_name)


def clamp_to_limits(euler: np.ndarray) -> np.ndarray:
    """Clip Euler angles (..., J, 3) in degrees to :data:`JOINT_LIMITS`."""
    return np.clip(euler, JOINT_LIMITS[..., 0], JOINT_LIMITS[..., 1])


def within_limits(euler: np.ndarray, tol: float = 1e-6) -> bool:
    return bool(np.all(euler >= JOINT_LIMITS[..., 0] - tol) and np.all(euler <= JOINT_LIMITS[..., 1] + tol))


def euler_to_rotmat(euler_deg):
    """XYZ Euler angles in degrees (..., 3) -> rotation matrices (..., 3, 3), as a torch tensor."""
    import roma
    import torch

    angles = torch.as_tensor(np.radians(np.asarray(euler_deg, dtype=np.float64)))
    return roma.euler_to_rotmat("XYZ", angles)


# ---------------------------------------------------------------------------------------------
# The motion library
# ---------------------------------------------------------------------------------------------

@dataclass
class Clip:
    """A motion clip: Euler angles (T, J, 3) in degrees and a root offset (T, 3), at ``fps``."""

    motion: str
    seed: int
    euler: np.ndarray
    root_offset: np.ndarray
    fps: float = 30.0

    @property
    def n_frames(self) -> int:
        return len(self.euler)

    def rotations(self):
        return euler_to_rotmat(self.euler)


class _Pose:
    """Helper to write motions joint by joint, left side mirrored onto the right."""

    def __init__(self, t: int):
        self.euler = np.zeros((t, J, 3))

    def set(self, name, x=0.0, y=0.0, z=0.0):
        self.euler[:, JOINT_NAMES.index(name)] += np.stack(np.broadcast_arrays(x, y, z, subok=True), -1)
        return self

    def side(self, left_name, left, right):
        """Left-side angles ``left`` and right-side ``right``, both written as for the left."""
        self.set(left_name, *left)
        r = mirror_euler(np.stack(np.broadcast_arrays(*right), -1))
        self.set(_mirror_name(left_name), r[..., 0], r[..., 1], r[..., 2])
        return self


def _arms_down(p: _Pose, lower: float, forward=0.0, elbow=-10.0):
    p.side("LeftArm", (0, forward, -lower), (0, forward, -lower))
    p.side("LeftForeArm", (0, elbow, 0), (0, elbow, 0))


def _gait(phase, r, speed):
    """Walk (speed 0) to run (speed 1): legs and arms swing in opposition."""
    s = 2 * np.pi * phase
    p = _Pose(len(phase))
    hip = r.uniform(20, 30) + 15 * speed
    knee_amp = r.uniform(25, 40) + 45 * speed
    p.side("LeftUpLeg", (-hip * np.sin(s), 0, 3), (-hip * np.sin(s + np.pi), 0, 3))
    p.side("LeftLeg", (10 + knee_amp * np.clip(np.sin(s - 1.2), 0, None), 0, 0),
           (10 + knee_amp * np.clip(np.sin(s + np.pi - 1.2), 0, None), 0, 0))
    p.side("LeftFoot", (8 * np.sin(s + 0.6), 0, 0), (8 * np.sin(s + np.pi + 0.6), 0, 0))
    swing = r.uniform(15, 25) + 20 * speed
    _arms_down(p, r.uniform(70, 80) - 15 * speed, elbow=-15 - 70 * speed)
    p.side("LeftArm", (0, swing * np.sin(s), 0), (0, swing * np.sin(s + np.pi), 0))
    p.set("Spine1", x=4 + 10 * speed, y=6 * np.sin(s))
    p.set("LowerBack", x=2 + 6 * speed)
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = (0.008 + 0.02 * speed) * np.cos(2 * s)
    return p.euler, offset


def walk(phase, r):
    return _gait(phase, r, speed=r.uniform(0.0, 0.2))


def run(phase, r):
    return _gait(phase, r, speed=r.uniform(0.75, 1.0))


def _bump(phase, start, end):
    """Smooth 0 -> 1 -> 0 bump over [start, end] of the phase."""
    x = np.clip((phase - start) / (end - start), 0, 1)
    return np.sin(np.pi * x) ** 2


def jump(phase, r):
    p = _Pose(len(phase))
    crouch = _bump(phase, 0.0, 0.45) + _bump(phase, 0.65, 1.0)
    air = _bump(phase, 0.35, 0.75)
    depth = r.uniform(0.6, 1.0)
    p.side("LeftUpLeg", (-70 * depth * crouch - 10 * air, 0, 5), (-70 * depth * crouch - 10 * air, 0, 5))
    p.side("LeftLeg", (110 * depth * crouch + 15 * air, 0, 0), (110 * depth * crouch + 15 * air, 0, 0))
    p.side("LeftFoot", (-25 * crouch + 25 * air, 0, 0), (-25 * crouch + 25 * air, 0, 0))
    p.set("LowerBack", x=30 * depth * crouch)
    p.set("Spine1", x=10 * crouch)
    arms_up = r.uniform(60, 95)
    p.side("LeftArm", (0, 30 * crouch, -70 + (70 + arms_up) * air),
           (0, 30 * crouch, -70 + (70 + arms_up) * air))
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = r.uniform(0.15, 0.3) * air - 0.15 * depth * crouch
    return p.euler, offset


def wave(phase, r):
    """One arm raised to the side and twisted so the elbow bends upward; the forearm swings."""
    s = 2 * np.pi * phase * r.integers(2, 4)
    p = _Pose(len(phase))
    lift = np.clip(phase * 6, 0, 1) * np.clip((1 - phase) * 6, 0, 1)  # raise, wave, lower
    raise_ = r.uniform(0, 30)
    wave_arm = (-80 * lift, 0 * phase, (75 + raise_) * lift - 75)
    wave_fore = (20 * np.sin(s) * lift, (-90 + 25 * np.sin(s)) * lift - 10 * (1 - lift), 0 * phase)
    rest_arm, rest_fore = (0 * phase, 0 * phase, -75 + 0 * phase), (0 * phase, -10 + 0 * phase, 0 * phase)
    left = r.random() < 0.5
    p.side("LeftArm", *((wave_arm, rest_arm) if left else (rest_arm, wave_arm)))
    p.side("LeftForeArm", *((wave_fore, rest_fore) if left else (rest_fore, wave_fore)))
    p.set("Head", y=10 * (1 if left else -1) * lift, z=5 * np.sin(s / 2))
    return p.euler, np.zeros((len(phase), 3))


def reach(phase, r):
    p = _Pose(len(phase))
    b = _bump(phase, 0.05, 0.95)
    target_up = r.uniform(-40, 50)
    target_fwd = r.uniform(-100, -50)
    both = r.random() < 0.4
    _arms_down(p, 75 * np.ones_like(phase))
    lower, fwd = 75, 0
    left = (0, (target_fwd - fwd) * b, (target_up + lower) * b)
    right = left if both else (0, -10 * b, 0 * b)
    p.side("LeftArm", left, right)
    p.side("LeftForeArm", (0, 10 * b, 0), (0, (10 if both else 0) * b, 0))
    p.set("LowerBack", x=r.uniform(5, 25) * b, y=r.uniform(-15, 15) * b)
    p.set("Spine1", x=10 * b)
    p.side("LeftUpLeg", (-15 * b, 0, 0), (10 * b, 0, 0))
    return p.euler, np.zeros((len(phase), 3))


def squat(phase, r):
    p = _Pose(len(phase))
    b = _bump(phase, 0.0, 1.0) * r.uniform(0.7, 1.0)
    p.side("LeftUpLeg", (-100 * b, 0, 12 * b), (-100 * b, 0, 12 * b))
    p.side("LeftLeg", (125 * b, 0, 0), (125 * b, 0, 0))
    p.side("LeftFoot", (-30 * b, 0, 0), (-30 * b, 0, 0))
    p.set("LowerBack", x=30 * b)
    p.set("Spine1", x=10 * b)
    p.side("LeftArm", (0, -85 * b, -75 + 75 * b), (0, -85 * b, -75 + 75 * b))
    return p.euler, np.zeros((len(phase), 3))


def kick(phase, r):
    p = _Pose(len(phase))
    chamber = _bump(phase, 0.1, 0.6)
    extend = _bump(phase, 0.3, 0.7)
    height = r.uniform(60, 100)
    left = r.random() < 0.5
    kick_leg = (-height * np.maximum(chamber, extend), 0, 5 * extend)
    kick_knee = (100 * chamber * (1 - extend) + 10, 0, 0)
    stand_leg = (5 * extend, 0, 0)
    legs = (kick_leg, stand_leg) if left else (stand_leg, kick_leg)
    knees = (kick_knee, (5, 0, 0)) if left else ((5, 0, 0), kick_knee)
    p.side("LeftUpLeg", *legs)
    p.side("LeftLeg", *knees)
    p.side("LeftArm", (0, 20 * extend, -60 + 40 * extend), (0, -20 * extend, -60 + 40 * extend))
    p.side("LeftForeArm", (0, -40 * np.ones_like(phase), 0), (0, -40 * np.ones_like(phase), 0))
    p.set("LowerBack", x=-10 * extend)
    return p.euler, np.zeros((len(phase), 3))


def sit(phase, r):
    p = _Pose(len(phase))
    b = np.clip(_bump(phase, 0.0, 1.0) * 1.6, 0, 1)
    p.side("LeftUpLeg", (-90 * b, 0, 8 * b), (-90 * b, 0, 8 * b))
    p.side("LeftLeg", (90 * b, 0, 0), (90 * b, 0, 0))
    p.set("LowerBack", x=r.uniform(-5, 15) * b)
    p.side("LeftArm", (0, -30 * b, -75), (0, -30 * b, -75))
    p.side("LeftForeArm", (0, -50 * b, 0), (0, -50 * b, 0))
    p.set("Head", x=r.uniform(-10, 15) * b)
    offset = np.zeros((len(phase), 3))
    offset[:, 1] = -0.22 * b
    return p.euler, offset


def bow(phase, r):
    p = _Pose(len(phase))
    b = _bump(phase, 0.05, 0.95) * r.uniform(0.6, 1.0)
    _arms_down(p, 78 * np.ones_like(phase), elbow=-5)
    p.side("LeftUpLeg", (-35 * b, 0, 2), (-35 * b, 0, 2))
    p.set("LowerBack", x=40 * b)
    p.set("Spine", x=25 * b)
    p.set("Spine1", x=15 * b)
    p.set("Neck", x=15 * b)
    p.set("Head", x=10 * b)
    return p.euler, np.zeros((len(phase), 3))


def dance(phase, r):
    """A free mix: every major joint follows its own slow sinusoids inside its limits."""
    t = len(phase)
    euler = np.zeros((t, J, 3))
    centre = JOINT_LIMITS.mean(-1)
    half = (JOINT_LIMITS[..., 1] - JOINT_LIMITS[..., 0]) / 2
    base = centre + half * r.uniform(-0.3, 0.3, size=(J, 3))
    for k in range(2):
        freq = r.integers(1, 4, size=(J, 3))
        ph = r.uniform(0, 2 * np.pi, size=(J, 3))
        amp = half * r.uniform(0.1, 0.35, size=(J, 3))
        euler += amp * np.sin(2 * np.pi * freq * phase[:, None, None] + ph)
    euler += base
    offset = np.zeros((t, 3))
    offset[:, 1] = 0.02 * np.sin(4 * np.pi * phase * r.integers(1, 4))
    arms = [JOINT_NAMES.index(n) for n in ("LeftArm", "RightArm")]
    euler[:, arms, 2] -= np.array([1, -1]) * 30  # keep the arms nearer the body on average
    return euler, offset


#: name -> generator ``f(phase (T,), rng) -> (euler (T, J, 3) degrees, root offset (T, 3))``.
MOTIONS = {f.__name__: f for f in (walk, run, jump, wave, reach, squat, kick, sit, bow, dance)}

#: Clip seeds: training clips use seeds from 0, validation clips (for choosing settings) from
#: VALIDATION_SEED_START, held-out test clips from TEST_SEED_START: three disjoint ranges.
VALIDATION_SEED_START = 500_000
TEST_SEED_START = 1_000_000


def make_clip(motion: str, seed: int, n_frames: int | None = None, fps: float = 30.0) -> Clip:
    """Generate a clip of ``motion`` from ``seed`` (deterministic); angles within the limits."""
    if motion not in MOTIONS:
        raise ValueError(f"unknown motion {motion!r}: choose from {', '.join(MOTIONS)}")
    rng = np.random.default_rng([seed, list(MOTIONS).index(motion)])
    n_frames = n_frames or int(rng.integers(60, 121))
    phase = np.arange(n_frames) / n_frames
    euler, offset = MOTIONS[motion](phase, rng)
    # a little per-clip style: small constant offsets on the spine and head
    style = np.zeros((J, 3))
    for name in ("LowerBack", "Spine1", "Head"):
        style[JOINT_NAMES.index(name)] = rng.normal(0, 3, size=3)
    return Clip(motion, seed, clamp_to_limits(euler + style).astype(np.float32),
                offset.astype(np.float32), fps)


def clip_seeds(split: str, per_motion: int) -> list[int]:
    """The seeds of the ``split`` clips ("train", "validation" or "test"): disjoint ranges, never shared."""
    starts = {"train": 0, "validation": VALIDATION_SEED_START, "test": TEST_SEED_START}
    if split not in starts:
        raise ValueError(f"split must be 'train', 'validation' or 'test', got {split!r}")
    if per_motion > VALIDATION_SEED_START:
        raise ValueError(f"at most {VALIDATION_SEED_START} clips per motion and split, got {per_motion}")
    return list(range(starts[split], starts[split] + per_motion))


def random_pose(rng: np.random.Generator, n: int = 1, spread: float = 0.5) -> np.ndarray:
    """Random poses (n, J, 3) in degrees: each angle drawn around the joint's neutral range,
    ``spread`` of the way to its limits (a Beta distribution keeps extremes rare)."""
    lo, hi = JOINT_LIMITS[..., 0], JOINT_LIMITS[..., 1]
    neutral = np.clip(0.0, lo, hi)
    u = rng.beta(2.0, 2.0, size=(n, J, 3))
    target = lo + u * (hi - lo)
    euler = neutral + spread * (target - neutral)
    # arms mostly lowered, as people hold them
    arms = [JOINT_NAMES.index(n) for n in ("LeftArm", "RightArm")]
    euler[:, arms, 2] += np.array([-1, 1]) * rng.uniform(20, 60, size=(n, 1))
    return clamp_to_limits(euler).astype(np.float32)


def mirror_pose(euler: np.ndarray) -> np.ndarray:
    """The left-right mirror image of poses (..., J, 3): swap each Left joint with its Right
    twin, then mirror the angles (x, -y, -z). Mirroring twice gives the pose back."""
    swap = [JOINT_NAMES.index(_mirror_name(n)) if _mirror_name(n) != n
            else JOINT_NAMES.index(_unmirror_name(n)) for n in JOINT_NAMES]
    return mirror_euler(np.asarray(euler)[..., swap, :])


def _unmirror_name(name: str) -> str:
    for a, b in (("Right", "Left"), ("RThumb", "LThumb"), ("RHip", "LHip")):
        if name.startswith(a):
            return b + name[len(a):]
    return name
