"""The real humanoids read by both shape decoders, the shipped one and the rested one (a report, #18).

For each real humanoid of the ``real`` suite: whether ``prepare(route=True)`` routes it (its rest
estimate turns a limb of a body a human fits), and, fitted by each decoder alone (``fit_character``
with the decoder's training codes as the start): the fit's final occupancy loss and the part accuracy
against the parts of its own rig (None where the rig's bone names do not tell the limbs apart).

A report on the real suite, read after the choices it bears on (session 38 kept routing opt-in on
the validation pool's rule): it chooses nothing. It asks two questions of the routing's one bad
case, the red panda astronaut (parts 25.4% -> 10.3% routed): does its fit's loss say that the rested
decoder misread it (a wrong basin shows as a higher loss), and is the rested decoder's reading of
parts better only where routing sends characters to it?

    python benchmarks/real_decoders.py        # -> benchmarks/results/real_decoders.json, about 2 min

Result (session 39): the red panda's rested fit has the *lower* loss (0.549 against 0.568): no basin
the loss can see. Every fit's loss is 0.38-0.63 under both decoders (session 36 saw about 0.13 on a
stylized validation character, by hand): neither decoder fits these shapes. The rested decoder reads
parts better on 6 of the 9 labelled humanoids (mean 40.2% -> 53.2%), two of them not routed (the
witch 58.8 -> 83.1, the frog astronaut 27.3 -> 44.6), worse on the red panda, the adventurer and the
flamingo astronaut.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402


def main() -> int:
    from zpt_lib.evaluate import REAL_HUMANOIDS, real_characters
    from zpt_lib.metrics import part_accuracy
    from zpt_lib.notebook import setup
    from zpt_lib.pipeline import load_models, prepare, rested_models
    from zpt_lib.shape import fit_character

    setup()
    decoders = {"shipped": load_models()}
    decoders["rested"] = rested_models(decoders["shipped"])
    rows = []
    for character in real_characters(REAL_HUMANOIDS):
        row = {"character": character.name,
               "routed": prepare(character, decoders["shipped"], route=True).meta["models"] == "rested"}
        for name, models in decoders.items():
            fit = fit_character(models.shape, character, init=models.shape_codes)
            row[name] = {"loss": fit.final_loss,
                         "parts": None if character.parts is None else part_accuracy(fit.parts, character.parts)}
        rows.append(row)
        print(f"{row['character']:36s} {'routed' if row['routed'] else '      '}  loss {row['shipped']['loss']:.3f} "
              f"-> {row['rested']['loss']:.3f}  parts {row['shipped']['parts'] or float('nan'):5.1f} -> "
              f"{row['rested']['parts'] or float('nan'):5.1f}")
    labelled = [r for r in rows if r["shipped"]["parts"] is not None]
    summary = {"labelled": len(labelled),
               "rested_parts_better": sum(r["rested"]["parts"] > r["shipped"]["parts"] for r in labelled),
               "parts_mean": {n: float(np.mean([r[n]["parts"] for r in labelled])) for n in decoders},
               "loss_range": [min(r[n]["loss"] for r in rows for n in decoders),
                              max(r[n]["loss"] for r in rows for n in decoders)]}
    print(summary)
    print("written", record("real_decoders", {"summary": summary, "per_character": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
