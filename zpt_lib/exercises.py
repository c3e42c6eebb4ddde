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
    return _report(True, f"your IoU matches the hand cases and the library ({lib:.2f} on the character).")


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
    return _report(True, f"{100 * want:.0f}% of this character's accessory vertices land in the right part.")
