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


# ---------------------------------------------------------------------------------------------
# The method's core, written by the learner: each check tests what the code does (it lowers the
# loss it should, leaves alone what it should, is invariant where the method needs it), not that
# it equals a hidden copy.
# ---------------------------------------------------------------------------------------------

def _occupancy_bce(model, code, points, inside) -> float:
    import torch
    import torch.nn.functional as Fn

    with torch.no_grad():
        x = torch.as_tensor(np.asarray(points), dtype=torch.float32)[None]
        logits = model(x, torch.as_tensor(np.asarray(code), dtype=torch.float32).reshape(1, -1))["occupancy"][0]
        return float(Fn.binary_cross_entropy_with_logits(logits, torch.as_tensor(np.asarray(inside), dtype=torch.float32)))


def check_fit_loop(my_fit_code, model, points, inside, start, held_out, library_code) -> None:
    """Exercise (02): the code-fit loop. The learner's code must lower the occupancy loss on points
    it never saw (``held_out``) well below the start's, leave every decoder weight as it was, and
    describe the character about as well as the library's fit (IoU within 0.1)."""
    import torch

    from zpt_lib.shape import occupancy_iou

    before = {k: v.clone() for k, v in model.state_dict().items()}
    try:
        code = my_fit_code(model, points, inside, start)
    except NotImplementedError:
        return _report(False, "my_fit_code still raises NotImplementedError; fill it in.")
    code = np.asarray(code.detach() if isinstance(code, torch.Tensor) else code, np.float32).reshape(-1)
    if code.shape != (model.config.code_dim,):
        return _report(False, f"the code has shape {code.shape}, expected ({model.config.code_dim},)")
    moved = [k for k, v in model.state_dict().items() if not torch.equal(v, before[k])]
    if moved:
        return _report(False, f"the decoder changed ({moved[0]} and {len(moved) - 1} more): optimise the code only")
    held_points, held_inside = held_out
    start_loss, loss = _occupancy_bce(model, start, *held_out), _occupancy_bce(model, code, *held_out)
    if not loss < 0.8 * start_loss:
        return _report(False, f"held-out occupancy loss {loss:.3f} against {start_loss:.3f} at the start: the fit "
                              "should lower it (is the code a leaf tensor with requires_grad, in the optimiser?)")
    mine, library = (occupancy_iou(model, c, held_points, held_inside) for c in (code, library_code))
    if mine < library - 0.1:
        return _report(False, f"held-out IoU {mine:.2f} against the library fit's {library:.2f}: more steps?")
    return _report(True, "your fit lowers the held-out occupancy loss by more than 20%, leaves the decoder as it "
                         "was, and its IoU is within 0.1 of the library's.")


def check_part_loss(my_part_loss) -> None:
    """Exercise (03): the part loss, cross-entropy over the labelled points only (label -1: none)."""
    import torch

    from zpt_lib.parts import K

    gen = torch.Generator().manual_seed(3)
    logits = torch.randn(50, K, generator=gen)
    parts = torch.randint(0, K, (50,), generator=gen)
    parts[::3] = -1  # a third of the points unlabelled (surface points of a stylized character)
    labelled = parts >= 0
    try:
        got = float(my_part_loss(logits, parts))
        uniform = float(my_part_loss(torch.zeros(50, K), parts))
        right = torch.full((50, K), -10.0)
        right[labelled, parts[labelled]] = 10.0
        confident = float(my_part_loss(right, parts))
        noisy = logits.clone()
        noisy[~labelled] = 100 * torch.randn(int((~labelled).sum()), K, generator=gen)
        ignored = float(my_part_loss(noisy, parts))
    except NotImplementedError:
        return _report(False, "my_part_loss still raises NotImplementedError; fill it in.")
    except IndexError:
        return _report(False, "an index error: the label -1 marks an unlabelled point; leave those points out")
    if abs(uniform - np.log(K)) > 1e-4:
        return _report(False, f"equal logits for all {K} parts should give log {K} = {np.log(K):.4f}, got {uniform:.4f}")
    if confident > 1e-3:
        return _report(False, f"logits confident in the right part should give about 0, got {confident:.4f}")
    if abs(ignored - got) > 1e-5:
        return _report(False, "changing the logits of unlabelled points changed the loss: leave them out")
    want = float(torch.nn.functional.cross_entropy(logits[labelled], parts[labelled]))
    if abs(got - want) > 1e-4:
        hint = " (a mean over the labelled points, not a sum?)" if abs(got - want * int(labelled.sum())) < 1e-3 else ""
        return _report(False, f"on random logits you get {got:.4f}, expected {want:.4f}{hint}")
    return _report(True, "log K for no preference, 0 for confident right answers, unlabelled points ignored.")


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q * np.sign(np.linalg.det(q))


def check_volume_loss(my_volume_loss) -> None:
    """Exercise (05): Eq. 5, the mean squared change of the distance within same-part point pairs.
    It must be 0 at rest and under any rigid motion, and grow with a stretch."""
    rng = np.random.default_rng(5)
    rest = rng.normal(size=(40, 3))
    i, j = rng.integers(0, 40, 60), rng.integers(0, 40, 60)
    moved = rest @ _rotation(rng).T + [0.3, -1.0, 2.0]
    small, big = rest * [1.1, 1.0, 1.0], rest * [1.3, 1.0, 1.0]
    try:
        at = {name: float(my_volume_loss(rest, posed, i, j))
              for name, posed in {"rest": rest, "rigid": moved, "small": small, "big": big}.items()}
    except NotImplementedError:
        return _report(False, "my_volume_loss still raises NotImplementedError; fill it in.")
    if abs(at["rest"]) > 1e-9:
        return _report(False, f"the rest pose itself gives {at['rest']:.4g}: nothing moved, so it must be 0")
    if abs(at["rigid"]) > 1e-9:
        return _report(False, f"a rotation and a translation give {at['rigid']:.4g}: a rigid motion keeps every "
                              "distance, so Eq. 5 must be 0 (compare distances, not positions)")
    if not 0 < at["small"] < at["big"]:
        return _report(False, f"a 10% stretch gives {at['small']:.4g} and a 30% one {at['big']:.4g}: the loss must "
                              "grow with the stretch")
    want = float(np.mean((np.linalg.norm(rest[i] - rest[j], axis=1) - np.linalg.norm(big[i] - big[j], axis=1)) ** 2))
    if abs(at["big"] - want) > 1e-6:
        return _report(False, f"on a 30% stretch you get {at['big']:.5f}, expected {want:.5f} (the mean over pairs "
                              "of the squared change in distance)")
    return _report(True, "0 at rest and under a rigid motion, growing with a stretch: your volume loss is Eq. 5.")


def check_driving_loss(my_driving_loss) -> None:
    """Exercise (05): the driving loss, the mean over the body's points of the squared distance
    between M's offsets and the body's own (GT) offsets."""
    rng = np.random.default_rng(6)
    target = rng.normal(size=(30, 3))
    error = rng.normal(size=(30, 3))
    try:
        same = float(my_driving_loss(target, target))
        one, two = float(my_driving_loss(target + error, target)), float(my_driving_loss(target + 2 * error, target))
    except NotImplementedError:
        return _report(False, "my_driving_loss still raises NotImplementedError; fill it in.")
    want = float((error ** 2).sum(1).mean())
    if abs(same) > 1e-9:
        return _report(False, f"offsets equal to the targets give {same:.4g}; expected 0")
    if abs(two - 4 * one) > 1e-6 * max(1.0, abs(one)):
        return _report(False, "doubling the error should quadruple a squared loss")
    if abs(one - want) > 1e-6:
        hint = " (sum over x, y, z, then the mean over points)" if abs(one - want / 3) < 1e-6 else ""
        return _report(False, f"you get {one:.5f}, expected {want:.5f}{hint}")
    return _report(True, "0 when M's offsets are the body's, and squared in the error: your driving loss is L_dr.")


def check_ttt_loop(my_fine_tune, field, character, body, codes) -> None:
    """Exercise (05): a TTT loop. The learner's heads must lower the TTT objective on the pair,
    leave M's own weights alone, and do about as well as the library's loop (within 10%)."""
    import torch

    from zpt_lib import ttt as T

    cfg = T.TTTConfig()
    before = {k: v.clone() for k, v in field.state_dict().items()}
    try:
        params = my_fine_tune(field, character, body, codes, cfg)
    except NotImplementedError:
        return _report(False, "my_fine_tune still raises NotImplementedError; fill it in.")
    reference = T.head_copies(field, len(codes), cfg.heads, cfg.layers)
    if not isinstance(params, dict) or params.keys() != reference.keys() or \
            any(params[k].shape != reference[k].shape for k in reference):
        return _report(False, "return the tuned copies, a dict shaped like T.head_copies(field, len(codes), ...)")
    moved = [k for k, v in field.state_dict().items() if not torch.equal(v, before[k])]
    if moved:
        return _report(False, f"M's own weights changed ({moved[0]}): tune the copies only")
    pair = T.tuning_pair(field, character, body, codes, cfg)
    library, _ = T.fine_tune(field, character, body, codes, cfg)
    with torch.no_grad():
        start = float(T.objective(T.ttt_losses(field, pair, reference), cfg).sum())
        mine = float(T.objective(T.ttt_losses(field, pair, {k: v.detach() for k, v in params.items()}), cfg).sum())
        theirs = float(T.objective(T.ttt_losses(field, pair, library), cfg).sum())
    if not mine < start:
        return _report(False, f"the objective went from {start:.4f} to {mine:.4f}: it should fall (zero_grad, "
                              "backward, step, in that order?)")
    if mine > theirs + 0.1 * (start - theirs):
        return _report(False, f"objective {mine:.4f} against the library loop's {theirs:.4f} (start {start:.4f}): "
                              f"{cfg.steps} steps of Adam at lr {cfg.lr} get further")
    # no number in the message: it varies by CPU, and nbval compares this line
    return _report(True, "your loop lowers the TTT objective about as far as the library's does, and M itself is "
                         "untouched.")


def check_per_part_accuracy(my_per_part_accuracy) -> None:
    """Exercise (07b): for each GT part, the share of its vertices predicted in it (NaN for a part
    with no vertex). Its count-weighted mean must be the overall part accuracy."""
    from zpt_lib.metrics import part_accuracy

    rng = np.random.default_rng(7)
    truth = rng.integers(0, 5, 200)
    truth[truth == 3] = 4  # part 3 has no vertex
    predicted = np.where(rng.random(200) < 0.7, truth, rng.integers(0, 6, 200))
    try:
        got = np.asarray(my_per_part_accuracy(predicted, truth, 6), float)
        perfect = np.asarray(my_per_part_accuracy(truth, truth, 6), float)
        order = rng.permutation(200)
        shuffled = np.asarray(my_per_part_accuracy(predicted[order], truth[order], 6), float)
    except NotImplementedError:
        return _report(False, "my_per_part_accuracy still raises NotImplementedError; fill it in.")
    if got.shape != (6,):
        return _report(False, f"one value per part: expected shape (6,), got {got.shape}")
    present = np.isin(np.arange(6), truth)
    if not (np.isnan(got[~present]).all() and np.isnan(perfect[~present]).all()):
        return _report(False, "a part with no vertex in the truth has no accuracy: give it NaN, not 0 or 1")
    if not np.allclose(perfect[present], 1.0):
        return _report(False, "a perfect prediction must score 1 on every part it has")
    if not np.allclose(got[present], shuffled[present]):
        return _report(False, "shuffling the vertices (both arrays alike) changed your answer")
    counts = np.bincount(truth, minlength=6)
    overall, want = float(np.nansum(got * counts) / counts.sum()), part_accuracy(predicted, truth) / 100
    if abs(overall - want) > 1e-9:
        return _report(False, f"weighted by each part's vertex count your values average to {overall:.4f}, but the "
                              f"overall accuracy is {want:.4f}: divide by the part's own count")
    return _report(True, "NaN where a part is absent, 1 for a perfect answer, and weighted by the parts' sizes your "
                         "values give the overall accuracy back.")


def check_robust_hold(my_hold) -> None:
    """Exercise (04): the Geman-McClure hold of the joint fit, r^2 / (1 + r^2) with r = d / sigma."""
    from zpt_lib.joint_fit import robust_hold

    distances = np.array([0.0, 0.01, 0.05, 0.1, 0.5, 3.0])
    try:
        for sigma in (0.05, 0.2):
            got = np.asarray(my_hold(distances, sigma), np.float64)
            want = robust_hold(distances, sigma)
            if got.shape != want.shape:
                return _report(False, f"my_hold gave shape {got.shape} for {len(distances)} distances; one value each")
            if not np.allclose(got, want, atol=1e-9):
                k = int(np.argmax(np.abs(got - want)))
                hint = (" (that is r^2 alone: it never lets go)" if np.isclose(got[k], (distances[k] / sigma) ** 2)
                        else "")
                return _report(False, f"my_hold(d={distances[k]}, sigma={sigma}) gave {got[k]:.4f}, expected "
                                      f"{want[k]:.4f}{hint}")
    except NotImplementedError:
        return _report(False, "my_hold still raises NotImplementedError; fill it in.")
    return _report(True, "your hold is 0 at the field's joint, 1/2 at one sigma and close to 1 far off, "
                         "as the library's.")


def check_carried_weights(my_carried_weights) -> None:
    """Exercise (04): skin weights carried over from a fitted body, the inverse-distance mean of each
    vertex's nearest body vertices' weights (:func:`zpt_lib.joint_fit.carried_weights`)."""
    from zpt_lib.joint_fit import carried_weights

    rng = np.random.default_rng(4)
    body = rng.uniform(-1, 1, size=(60, 3))
    weights = rng.dirichlet(np.ones(5), size=60)
    vertices = rng.uniform(-1.2, 1.2, size=(40, 3))
    try:
        for neighbours in (1, 4):
            got = np.asarray(my_carried_weights(vertices, body, weights, neighbours), np.float64)
            want = carried_weights(vertices, body, weights, neighbours)[0]
            if got.shape != want.shape:
                return _report(False, f"my_carried_weights gave shape {got.shape}; expected {want.shape} "
                                      "(a row of weights per vertex)")
            if not np.allclose(got, want, atol=1e-5):
                sums = got.sum(1)
                hint = (" (its rows do not sum to 1: divide the shares by their sum)"
                        if not np.allclose(sums, 1, atol=1e-4) else
                        " (is each neighbour counted by 1 / its distance, not equally?)")
                worst = int(np.argmax(np.abs(got - want).max(1)))
                return _report(False, f"with {neighbours} neighbour(s), vertex {worst}'s weights differ from the "
                                      f"library's{hint}")
    except NotImplementedError:
        return _report(False, "my_carried_weights still raises NotImplementedError; fill it in.")
    return _report(True, "your weights match the library's: each vertex takes its nearest body vertices' weights, "
                         "the nearer ones counted more.")


def check_bone_heat(my_bone_heat) -> None:
    """Exercise (04): bone heat's sources, each vertex heated by its nearest bone by one over the
    squared distance, for that bone's joint (:func:`zpt_lib.joint_fit.bone_heat`)."""
    from zpt_lib.joint_fit import bone_heat

    rng = np.random.default_rng(5)
    distance = rng.uniform(0.01, 0.5, size=(30, 7))
    distance[3, [1, 4]] = 0.005  # two bones equally near: they share the vertex
    owner = np.array([0, 0, 1, 2, 3, 3, 4])  # two joints with two bones each
    want_heat, want_nearest = bone_heat(distance, owner, 5)
    try:
        heat, nearest = (np.asarray(x, np.float64) for x in my_bone_heat(distance, owner, 5))
    except NotImplementedError:
        return _report(False, "my_bone_heat still raises NotImplementedError; fill it in.")
    if heat.shape != want_heat.shape or nearest.shape != want_nearest.shape:
        return _report(False, f"my_bone_heat gave shapes {heat.shape} and {nearest.shape}; expected "
                              f"{want_heat.shape} (a heat per vertex) and {want_nearest.shape} (a row per vertex, "
                              "a column per joint)")
    if not np.allclose(heat, want_heat, rtol=1e-9):
        k = int(np.argmax(np.abs(heat - want_heat)))
        hint = " (one over the distance, not its square?)" if np.isclose(heat[k], 1 / distance[k].min()) else ""
        return _report(False, f"vertex {k}'s heat is {heat[k]:.4g}, expected {want_heat[k]:.4g}{hint}")
    if not np.allclose(nearest, want_nearest, atol=1e-9):
        k = int(np.argmax(np.abs(nearest - want_nearest).max(1)))
        hint = (" (two bones are equally near it: each gets half)" if k == 3 else
                " (a bone's share goes to its owner joint: several bones can belong to one joint)")
        return _report(False, f"vertex {k}'s row of nearest joints differs from the library's{hint}")
    return _report(True, "your heat and sources match the library's: the nearest bone heats each vertex by 1/d^2, "
                         "for the joint it belongs to.")
