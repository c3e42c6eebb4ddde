"""Check cells for the exercises of the method notebooks (02 onwards): each prints "Correct! ..."
or "Not yet: ..." to tell the learner whether the answer is right, never a bare assert.
(The data notebook's checks are in ``data_gen.exercises``.)"""

from __future__ import annotations

import numpy as np


def _report(ok: bool, message: str) -> None:
    print(("Correct! " if ok else "Not yet: ") + message)


def check_iou(iou, model, code, held_out) -> None:
    """Exercise (02): occupancy IoU of two boolean arrays."""
    from zpt_lib.shape import occupancy_iou, predict

    cases = [([1, 1, 0, 0], [1, 0, 1, 0], 1 / 3), ([1, 1], [1, 1], 1.0), ([0, 0], [0, 0], 1.0),
             ([1, 0, 0], [0, 0, 1], 0.0)]
    try:
        for p, t, want in cases:
            got = float(iou(np.array(p, bool), np.array(t, bool)))
            if abs(got - want) > 1e-9:
                return _report(False, f"my_iou({p}, {t}) gave {got:.4f}, expected {want:.4f}")
    except NotImplementedError:
        return _report(False, "my_iou still raises NotImplementedError; fill it in.")
    points, inside = held_out
    pred = predict(model, code, points)["occupancy"] > 0.5
    mine, lib = float(iou(pred, inside)), occupancy_iou(model, code, points, inside)
    if abs(mine - lib) > 1e-6:
        return _report(False, f"on the character your IoU is {mine:.4f}, the library's {lib:.4f}")
    # no IoU in the message: its last digit varies by CPU, and this line is compared by nbval
    return _report(True, "your IoU matches the hand cases and the library's on the character.")


def check_accessory_accuracy(accessory_accuracy, character, predicted_parts) -> None:
    """Exercise (03): the share of accessory vertices predicted in the part their accessory sits on."""
    sizes = character.meta["component_sizes"]
    mask = np.arange(character.n_vertices) >= sizes[0]
    want = float((predicted_parts[mask] == character.parts[mask]).mean())
    try:
        got = float(accessory_accuracy(predicted_parts, character))
    except NotImplementedError:
        return _report(False, "accessory_accuracy still raises NotImplementedError; fill it in.")
    if abs(got - want) > 1e-9:
        overall = float((predicted_parts == character.parts).mean())
        hint = " (that is the accuracy over all vertices)" if abs(got - overall) < 1e-9 else ""
        return _report(False, f"got {got:.4f}{hint}; count only the accessory vertices, after the body's "
                              f"{sizes[0]} vertices")
    return _report(True, "your accessory accuracy matches the library's on this character.")


def check_geodesic(rotation_angle) -> None:
    """Exercise (04): the angle, in degrees, of the rotation between two rotation matrices."""
    from zpt_lib.prior import geodesic_degrees

    rng = np.random.default_rng(4)
    axes = rng.normal(size=(6, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.array([0.0, 10.0, 45.0, 90.0, 135.0, 179.0])
    try:
        for axis, angle in zip(axes, angles):
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            R = np.eye(3) + np.sin(np.radians(angle)) * k + (1 - np.cos(np.radians(angle))) * k @ k
            B = np.linalg.qr(rng.normal(size=(3, 3)))[0]
            B *= np.sign(np.linalg.det(B))
            got = float(rotation_angle(B, R @ B))
            if abs(got - angle) > 1e-4:
                hint = " (degrees, not radians?)" if abs(got - np.radians(angle)) < 1e-4 else ""
                return _report(False, f"a {angle:.0f} degree turn gave {got:.4f}{hint}")
    except NotImplementedError:
        return _report(False, "rotation_angle still raises NotImplementedError; fill it in.")
    lib = float(geodesic_degrees(np.eye(3), R))
    return _report(True, f"your angles match, for every axis and from 0 to 179 degrees (library: {lib:.1f}).")


def check_edge_loss(edge_loss) -> None:
    """Exercise (05): the TTT edge loss, mean over faces of the three edges' | |e'| / |e| - 1 |."""
    rng = np.random.default_rng(5)
    rest = rng.normal(size=(6, 3))
    faces = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 0], [1, 3, 5]])
    cases = [(rest, 0.0, "the rest mesh itself"), (2 * rest, 3.0, "the mesh scaled by 2"),
             (rest + 0.1 * rng.normal(size=rest.shape), None, "a jittered mesh")]
    try:
        for posed, want, label in cases:
            if want is None:
                e = lambda v: np.stack([np.linalg.norm(v[faces[:, (k + 1) % 3]] - v[faces[:, k]], axis=1)  # noqa: E731
                                        for k in range(3)], 1)
                want = float(np.abs(e(posed) / e(rest) - 1).sum(1).mean())
            got = float(edge_loss(rest, posed, faces))
            if abs(got - want) > 1e-6:
                hint = " (sum the three edges of a face, then average over faces)" if abs(got - want / 3) < 1e-6 else ""
                return _report(False, f"for {label} you gave {got:.4f}, expected {want:.4f}{hint}")
    except NotImplementedError:
        return _report(False, "edge_loss still raises NotImplementedError; fill it in.")
    return _report(True, "your edge loss matches on the rest, scaled and jittered meshes.")


def check_els(my_els) -> None:
    """The learner's ``my_els(predicted, target, faces)`` against :func:`zpt_lib.metrics.els` on a
    rigid move, a uniform scale and a random squash of a sphere."""
    import trimesh

    from zpt_lib.metrics import els

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    v, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    rng = np.random.default_rng(0)
    cases = {"a rigid move": v + [0.1, 0.2, 0.0], "a 20% larger copy": 1.2 * v,
             "a random squash": v * [1.0, 0.7, 1.3] + rng.normal(0, 0.01, v.shape)}
    for name, posed in cases.items():
        try:
            got = float(my_els(posed, v, f))
        except NotImplementedError:
            return _report(False, "my_els still raises NotImplementedError; fill it in.")
        want = els(posed, v, f)
        if not np.isclose(got, want, atol=1e-6):
            hint = " (a stretch and a shrink must not cancel: |l_pred / l_gt - 1|)" if got > want else ""
            return _report(False, f"on {name} you get {got:.5f}, expected {want:.5f}{hint}.")
    _report(True, "your ELS matches on a rigid move (1.0), a uniform scale (0.8) and a squash.")
