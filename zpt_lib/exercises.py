"""Check cells for the course's exercises: each prints a message telling the learner whether
their answer is right ("Correct! ..." or "Not yet: ..."), never a bare assert.

Each check compares the learner's function against an independent property, not against a
copy of the solution.
"""

from __future__ import annotations

import numpy as np


def _report(ok: bool, message: str) -> None:
    print(("Correct! " if ok else "Not yet: ") + message)


def check_mirror_pose(mirror_pose, body) -> None:
    """Exercise (01): mirror a pose left <-> right. The mirrored pose must put the left hand
    where the original put the right hand (reflected in x), and mirroring twice is the identity."""
    from data_gen.poses import euler_to_rotmat, make_clip
    from zpt_lib.skeleton import forward_kinematics

    euler = make_clip("wave", 0).euler[40]
    try:
        mirrored = np.asarray(mirror_pose(euler))
    except NotImplementedError:
        return _report(False, "mirror_pose still raises NotImplementedError; fill it in.")
    if mirrored.shape != euler.shape:
        return _report(False, f"expected shape {euler.shape}, got {mirrored.shape}")
    if not np.allclose(np.asarray(mirror_pose(mirrored)), euler, atol=1e-4):
        return _report(False, "mirroring twice should give the original pose back")

    def joints(e):
        pos, _ = forward_kinematics(euler_to_rotmat(e)[None], body.joints.astype(np.float64),
                                    body.joint_parents)
        return pos[0].numpy()

    names = body.joint_names
    original, flipped = joints(euler), joints(mirrored)
    left, right = names.index("LeftHand"), names.index("RightHand")
    expected = original[right] * np.array([-1, 1, 1])
    error = float(np.linalg.norm(flipped[left] - expected))
    if error > 0.01:
        return _report(False, f"the mirrored left hand is {error:.3f} away from the reflected right hand")
    return _report(True, f"the mirrored left hand lands on the reflected right hand (error {error:.1e}).")
