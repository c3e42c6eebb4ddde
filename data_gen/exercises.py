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
    # the error is rounding noise (0 on one CPU, 7e-18 on another): say its bound, not its digits
    bound = "below 1e-9" if error < 1e-9 else f"{error:.1e}"
    return _report(True, f"the mirrored left hand lands on the reflected right hand (error {bound}).")


def check_rigid_weights(rigid_weights, character) -> None:
    """Exercise (01): skin a new accessory (a wand in the right hand) rigidly to one bone. Posed
    with a clip frame, the wand must keep its shape and keep its distance to the hand."""
    import trimesh

    from data_gen.poses import euler_to_rotmat, make_clip
    from zpt_lib.skeleton import pose_character

    hand = character.joints[character.joint_names.index("RightHand")]
    wand = trimesh.creation.cylinder(radius=0.008, segment=[hand + [-0.02, 0, 0], hand + [-0.02, 0.25, 0]])
    points = np.asarray(wand.vertices, np.float32)
    try:
        weights = np.asarray(rigid_weights(len(points), "RightHand"), np.float32)
    except NotImplementedError:
        return _report(False, "rigid_weights still raises NotImplementedError; fill it in.")
    n_joints = len(character.joint_names)
    if weights.shape != (len(points), n_joints):
        return _report(False, f"expected weights of shape ({len(points)}, {n_joints}), got {weights.shape}")
    if not np.allclose(weights.sum(1), 1, atol=1e-5):
        return _report(False, "each vertex's weights must sum to 1")
    from dataclasses import replace

    both = replace(character, vertices=np.concatenate([character.vertices, points]),
                   faces=character.faces, skin_weights=np.concatenate([character.skin_weights, weights]),
                   parts=None)
    posed = pose_character(both, euler_to_rotmat(make_clip("wave", 0).euler[40]))[character.n_vertices:]
    rest_d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    posed_d = np.linalg.norm(posed[:, None] - posed[None], axis=-1)
    if np.abs(rest_d - posed_d).max() > 1e-4:
        return _report(False, "the wand bends or stretches when posed: bind every vertex to one bone only")
    if np.linalg.norm(posed - points, axis=1).mean() < 0.01:
        return _report(False, "the wand did not move with the waving hand: bind it to the RightHand bone")
    return _report(True, "the wand stays rigid and follows the right hand.")


def check_smooth_min(smooth_min) -> None:
    """Exercise (07a): the log-sum-exp smooth minimum over the last axis with blend width ``k``.
    Checked by its properties: never above the minimum, at most ``k log n`` below it, equal to
    ``min - k log 2`` for two equal values, the plain minimum for values far apart."""
    rng = np.random.default_rng(0)
    d = rng.normal(0, 0.05, (200, 6))
    k = 0.01
    try:
        out = np.asarray(smooth_min(d, k), float)
    except NotImplementedError:
        return _report(False, "smooth_min still raises NotImplementedError; fill it in.")
    if out.shape != (200,):
        return _report(False, f"expected one value per row, shape (200,), got {out.shape}")
    low = d.min(1)
    if np.any(out > low + 1e-9):
        return _report(False, "a smooth minimum is never above the plain minimum")
    if np.any(out < low - k * np.log(6) - 1e-9):
        return _report(False, "with 6 values it is at most k log 6 below the minimum")
    twins = float(np.asarray(smooth_min(np.array([[0.3, 0.3]]), k))[0])
    if abs(twins - (0.3 - k * np.log(2))) > 1e-9:
        return _report(False, f"two equal values 0.3 should give 0.3 - k log 2 = {0.3 - k * np.log(2):.6f}, got {twins:.6f}")
    far = np.asarray(smooth_min(np.array([[1.0, 50.0]]), k), float)
    if not np.isfinite(far).all() or abs(far[0] - 1.0) > 1e-9:
        return _report(False, "for values far apart it should be the plain minimum (mind overflow: subtract the "
                              "minimum before taking exp)")
    return _report(True, "below the minimum by at most k log n, exact for equal and for far-apart values.")
