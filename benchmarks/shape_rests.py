"""How well a shape decoder reads characters that do not rest in a T-pose (#18 item 2): part
accuracy and occupancy IoU of a new character's fitted code, for the shipped decoder and a
candidate, on the A- and T-posed validation copies of ``rest_estimate.py`` (stylized validation
characters, each at a rest drawn from ``data_gen.rests`` and at its T-pose, normalised and bare as a
loaded file is). The fit is the one ``prepare`` runs (:func:`zpt_lib.shape.fit_character`, the
decoder's default schedule, started from its training codes); the GT parts are the character's own.

Why it matters: M reads every vertex through the shape decoder (its embedding and part
probabilities, :meth:`zpt_lib.nets.PoseField.features`) and test-time training keeps the parts
rigid, so a decoder that cannot fit a character's rest hands the field wrong features and TTT
wrong parts. The shipped decoder was trained on T-posed bodies only.

Un-posing (``--unpose``, session 27): #18 item 2's other reading, the rest undone on the mesh before the decoder
reads it. Each A-posed copy is taken back to a T-pose by the body the joint fit leaves in it (:func:`unposed`: the
estimated rest's rotations inverted about the fitted joints, with the carried skin weights, and with the character's
own weights as a reference) and read by the shipped decoder; the T-posed copy is what a perfect un-posing would give.

    python benchmarks/shape_rests.py [--candidate out/experiments/shape_rest/shape_human.pt] [--characters 12]
        [--record shape_rests]
    python benchmarks/shape_rests.py --unpose --record shape_rests_unposed

``shape_rests_unposed.json`` (session 27, 12 characters): un-posed with the carried weights the A-posed copies read
measurably better than as they rest (parts 66.4% -> 72.1%, +5.7 [+1.4, +11.2]; IoU 0.426 -> 0.472, +0.045 [+0.014,
+0.076]), with their own weights no better than that (73.8%, IoU 0.456), and far from their T-posed selves (92.1%,
0.664): the estimated rest, not the weights, is what limits it (the estimate reads the arms, not the elbows, knees or
the last degrees). Not yet tried through the pose field.

Results: ``benchmarks/results/shape_rests.json`` (session 27, 12 characters): the shipped decoder reads the A-posed
copies far worse than the T-posed ones (parts 66.4% against 92.1%, IoU 0.43 against 0.66). The candidate, the shipped
decoder fine-tuned 4,000 steps with one drawn-rest copy of every labelled body (``zpt train shape --profile full --data
data/full --game-copies 2 --real-characters --rest-copies 1 --start-from checkpoints/shape_human.pt --steps 4000``, 5.4
min; log ``checkpoints/logs/experiment_shape_rest_shape.*``; the checkpoint is not kept), is no measurable better on
the A-posed copies' parts (+4.3 [-3.7, +10.5]; IoU +0.033 [+0.002, +0.066]) and level on the T-posed ones; on its own
training copies at a drawn rest a fitted code reaches IoU 0.67, so it is the stylized characters at a new rest that it
does not generalise to.

Session 37, a wider decoder (``shape_rests_wide.json``; ``--pools stylized game --candidate
checkpoints/experiments/wide/shape_human.pt``, 12 characters a pool, :data:`RULE` written before the run; 2-core AMD
EPYC, 7 min): ``checkpoints/experiments/wide/`` is trained from scratch at twice the width (``--hidden 256``, 4
layers), on the shipped decoder's data (game-like copies, the two real training characters) plus one drawn-rest copy
of every labelled body (``--rest-copies 1``), 12,000 steps (37 min). It reads characters at a drawn rest far better:
stylized parts 66.4% -> 79.8% (+13.4 [+7.8, +19.6]), IoU +0.064 [+0.021, +0.102]; game-like 46.1% -> 79.2% (+33.1
[+19.7, +47.1]); game-like T-posed copies also better (+2.9 [+1.2, +4.6] points). **Not better by the rule**: the
stylized T-posed copies' parts -4.4 [-11.0, -0.5], IoU -0.028 [-0.084, +0.004], nearly all of it one fit gone to a
wrong basin (stylized_validation_35009: 89.8% -> 51.4%, IoU 0.62 -> 0.30; the fit schedule was chosen for the
shipped decoder). Its fit takes 3 times as long (5.5 s against 1.9 s on these copies).

Its control (``shape_rests_narrow_rests.json``, ``--candidate checkpoints/experiments/narrow_rests/shape_human.pt``):
the shipped width trained the same way reads the drawn rests as well (stylized parts +16.1 [+9.2, +23.6], game-like
+28.5 [+13.8, +43.3]) at the shipped fit's seconds, the T-posed copies a little worse (stylized parts -2.5 [-3.4,
-1.6], IoU -0.061; game-like IoU -0.018 [-0.030, -0.008]): not better by the rule. The drawn-rest copies from the
start do it, not the width.

``--tuned`` (``shape_rests_tuned.json``, ``--characters 6 --pools stylized game --tuned``, 4 min): the shipped
decoder's weights tuned on each copy alone fit it to IoU 0.76-0.77 at a drawn rest (the fitted code: 0.44-0.50) and
0.81-0.83 at the T-pose (0.65-0.68); the part head gains +2.7 [+0.7, +4.9] and +3.3 [-1.6, +7.9] points at the drawn
rests. The network's form can draw these shapes; its codes cannot reach them.

Session 40, the suited pool (``--pools suited --candidate checkpoints/rested/shape_human.pt --record
shape_rests_suited_rested``, 12 characters): ``data_gen.game.sample_suited_recipe``'s astronaut-like characters, made
for the case no validation pool held (session 39: the rested decoder misread the red-panda astronaut of the real suite,
its parts 25.4% -> 10.3%, while on 24 A-posed validation copies it was never more than a point worse). The reading,
written before the run: if the rested decoder's parts on the suited copies at a drawn rest are measurably lower than
the shipped decoder's (the paired interval below 0), the pool foresees that misread and a routing rule must be judged
on it too; if not, the misread is something the suited generator does not draw yet. Result (4 min): both decoders
read the suited copies far worse than the other pools' (shipped: parts 47.0% at a drawn rest, 64.0% T-posed); at a
drawn rest the rested decoder is better in the mean (+16.4 [+3.0, +29.7]), so by the reading the pool does not foresee
it; yet 2 of its 12 drawn-rest copies lose more than 10 points under it (135005 61.2 -> 39.3, 135011 59.0 -> 48.1) and
3 of 12 T-posed copies more than 20 (mean -5.9 [-13.7, +0.8]): the red panda's kind of misread, per character.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

#: The pools a copy is drawn from: ``--pools`` name -> ``validation_characters``' category.
POOLS = {"stylized": "human", "game": "game", "suited": "suited"}
#: The rule for a candidate decoder (session 37, written before its run): on every pool's copies at
#: a drawn rest (A) its part accuracy is measurably higher (the paired interval above 0), and on
#: every pool's T-posed copies its parts and IoU are not lower beyond a margin (the intervals' lower
#: ends above -2 points and -0.02). Speed is reported beside it, not judged here: the cold start's
#: budget is the speed benchmark's.
RULE = {"t_parts_above": -2.0, "t_iou_above": -0.02}


def read_copy(shape_model, init_codes, bare, truth_parts, fit=None) -> dict:
    """Part accuracy (%) and IoU of ``bare`` under a decoder, its code fitted as for a new character
    (``fit``: that fit, when already made)."""
    import torch

    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.metrics import part_accuracy
    from zpt_lib.shape import fit_character, occupancy_iou

    fit = fit or fit_character(shape_model, bare, init=init_codes, cache=False)
    points, inside = sample_occupancy(bare.vertices, bare.faces, 20_000, np.random.default_rng(5))
    return {"part_accuracy": float(part_accuracy(fit.parts, truth_parts)),
            "iou": float(occupancy_iou(shape_model, torch.as_tensor(fit.code), points, inside)),
            "seconds": float(fit.seconds)}


def read_tuned(shape_model, fitted_code, bare, truth_parts, steps: int = 300, lr: float = 5e-4) -> dict:
    """What the decoder's *form* can do on ``bare``: from its code fitted as for a new character
    (``fitted_code``), the decoder's weights tuned with the code on that character's occupancy samples alone (``steps`` Adam
    steps of 4,000 of the fit's 10,000 samples). IoU on the held samples of :func:`read_copy` and the
    part head's accuracy after tuning. A bound, not a method: the tuned decoder knows one shape."""
    import copy

    import torch
    import torch.nn.functional as Fn

    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.metrics import part_accuracy
    from zpt_lib.shape import occupancy_iou, predict_parts

    tuned = copy.deepcopy(shape_model)
    code = torch.as_tensor(fitted_code)[None].clone().requires_grad_(True)
    for p in tuned.parameters():
        p.requires_grad_(True)
    opt = torch.optim.Adam(list(tuned.parameters()) + [code], lr=lr)
    points, inside = sample_occupancy(bare.vertices, bare.faces, 10_000, np.random.default_rng(0))  # the fit's own
    x, y = torch.as_tensor(points)[None], torch.as_tensor(inside, dtype=torch.float32)
    gen = torch.Generator().manual_seed(0)
    for _ in range(steps):
        idx = torch.randint(len(y), (4000,), generator=gen)
        loss = Fn.binary_cross_entropy_with_logits(tuned.O(tuned.embed(x[:, idx], code))[0, :, 0], y[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    tuned.eval()
    held, held_inside = sample_occupancy(bare.vertices, bare.faces, 20_000, np.random.default_rng(5))
    code = code.detach()[0]
    return {"part_accuracy": float(part_accuracy(predict_parts(tuned, code, bare.vertices), truth_parts)),
            "iou": float(occupancy_iou(tuned, code, held, held_inside))}


def unposed(models, bare, weights=None):
    """``bare`` taken back to a T-pose by the body fitted to it (:func:`zpt_lib.joint_fit.unposed`, as
    ``prepare(rest="unpose")`` does), with the carried skin weights or ``weights`` (N, J): others, e.g.
    the character's own as a reference."""
    from zpt_lib.character import Character
    from zpt_lib.joint_fit import carried_weights, read_rest_rotations
    from zpt_lib.joint_fit import unposed as unposed_vertices
    from zpt_lib.pipeline import prepare

    ready = prepare(bare, models)
    fitted = ready.joint_fit
    if weights is None:
        weights, _ = carried_weights(bare.vertices, fitted.body_vertices, models.driving_body.skin_weights)
    back, _ = unposed_vertices(bare.vertices, fitted.joints, read_rest_rotations(models.prior, ready.rest),
                               list(models.prior.config.parents), weights)
    return Character(back, bare.faces, name=f"{bare.name}_unposed")


def summarise(rows: list, decoders: list) -> dict:
    """Per rest kind: each decoder's means and, for the candidate, its paired difference to the shipped."""
    from zpt_lib.metrics import paired_difference

    out = {}
    for pool in dict.fromkeys(r["pool"] for r in rows):
        for kind in ("A", "T"):
            hits = [r for r in rows if r["rest"] == kind and r["pool"] == pool]
            key = kind if pool == "stylized" else f"{pool}_{kind}"  # the stylized pool keeps session 27's keys
            out[key] = {}
            for name in decoders:
                if name not in hits[0]:  # the un-posed readings are of the A-posed copies only
                    continue
                entry = {m: float(np.mean([r[name][m] for r in hits])) for m in ("part_accuracy", "iou")}
                if "seconds" in hits[0][name]:
                    entry["seconds"] = float(np.median([r[name]["seconds"] for r in hits]))
                if name != "shipped":
                    entry.update({f"{m}_vs_shipped": paired_difference([r[name][m] for r in hits],
                                                                       [r["shipped"][m] for r in hits])
                                  for m in ("part_accuracy", "iou")})
                out[key][name] = entry
    return out


def verdict(summary: dict) -> dict:
    """:data:`RULE` read on a summary with a candidate: each clause and whether all hold."""
    clauses = {}
    for key, entry in summary.items():
        c = entry.get("candidate")
        if c is None:
            continue
        parts, iou = c["part_accuracy_vs_shipped"]["interval"], c["iou_vs_shipped"]["interval"]
        if key.endswith("A"):  # a rest other than the T-pose: measurably better parts
            clauses[f"{key}: parts interval above 0"] = parts[0] > 0
        else:  # the T-pose, where the shipped decoder is at its best: not measurably worse beyond a margin
            clauses[f"{key}: parts lower end above {RULE['t_parts_above']}"] = parts[0] > RULE["t_parts_above"]
            clauses[f"{key}: IoU lower end above {RULE['t_iou_above']}"] = iou[0] > RULE["t_iou_above"]
    return {"clauses": clauses, "better": bool(clauses) and all(clauses.values())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--candidate", help="a shape checkpoint (shape_human.pt) to read beside the shipped one")
    parser.add_argument("--characters", type=int, default=12)
    parser.add_argument("--unpose", action="store_true",
                        help="also read each A-posed copy un-posed to a T-pose by the fitted body (the shipped "
                             "decoder; with the carried weights, and with the character's own as a reference)")
    parser.add_argument("--tuned", action="store_true",
                        help="also read each copy with the shipped decoder's weights tuned on it alone (a bound on "
                             "what the decoder's form can fit, read_tuned)")
    parser.add_argument("--pools", nargs="+", choices=POOLS, default=["stylized"],
                        help="validation pools to draw the characters from (stylized: session 27's)")
    parser.add_argument("--record", default="shape_rests", help="record name under benchmarks/results/")
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    from benchmarks.rest_estimate import drawn_rests, rested_copy
    from benchmarks.shape_fit import validation_characters
    from zpt_lib.pipeline import load_models
    from zpt_lib.shape import fit_character, load_shape

    shipped = load_models()
    decoders = {"shipped": (shipped.shape, shipped.shape_codes)}
    if args.candidate:
        model, codes, _ = load_shape(args.candidate)
        decoders["candidate"] = (model, codes)
    # each pool draws its rests from the same seeded sequence (drawn_rests), so the stylized copies are session 27's
    copies = [(pool, *copy) for pool in args.pools
              for copy in drawn_rests(validation_characters(args.characters, POOLS[pool]))]
    rows = []
    for pool, character, kind, angles in tqdm(copies, desc="rested copies"):
        bare, _ = rested_copy(character, angles, f"{character.name}_{kind}")
        row = {"pool": pool, "character": character.name, "rest": kind, "angles": angles}
        fits = {name: fit_character(model, bare, init=codes, cache=False) for name, (model, codes) in decoders.items()}
        row.update({name: read_copy(model, codes, bare, character.parts, fits[name])
                    for name, (model, codes) in decoders.items()})
        if args.tuned:  # from the shipped decoder's own fit of the copy
            row["shipped_tuned"] = read_tuned(shipped.shape, fits["shipped"].code, bare, character.parts)
        if args.unpose and kind == "A":
            for name, weights in (("unposed", None), ("unposed_own_weights", character.skin_weights)):
                row[name] = read_copy(shipped.shape, shipped.shape_codes, unposed(shipped, bare, weights),
                                      character.parts)
        rows.append(row)
    summary = summarise(rows, list(decoders) + (["shipped_tuned"] if args.tuned else [])
                        + (["unposed", "unposed_own_weights"] if args.unpose else []))
    judged = verdict(summary) if args.candidate else None
    written = record(args.record, {
        "candidate": args.candidate,
        "pool": "validation characters of the pools named (benchmarks.shape_fit.validation_characters: stylized, "
                "game-like), each at a drawn rest (A) and at its T-pose (T): benchmarks.rest_estimate.drawn_rests",
        "pools": args.pools, "characters": args.characters, "unpose": args.unpose, "tuned": args.tuned, "rule": RULE,
        "verdict": judged, "summary": summary, "per_character": rows})
    for key in summary:
        for name, s in summary[key].items():
            line = f"{key:8s} {name:10s} parts {s['part_accuracy']:5.1f}%  IoU {s['iou']:.3f}"
            if "seconds" in s:
                line += f"  fit {s['seconds']:.2f} s"
            if name != "shipped":
                p, i = s["part_accuracy_vs_shipped"], s["iou_vs_shipped"]
                line += (f"   vs shipped: parts {p['mean']:+.1f} [{p['interval'][0]:+.1f}, {p['interval'][1]:+.1f}]"
                         f"  IoU {i['mean']:+.3f} [{i['interval'][0]:+.3f}, {i['interval'][1]:+.3f}]")
            print(line)
    if judged:
        for clause, holds in judged["clauses"].items():
            print(("  holds  " if holds else "  FAILS  ") + clause)
        print("the candidate is", "better" if judged["better"] else "not better", "by the rule")
    print("written", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
