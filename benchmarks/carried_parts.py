"""Where a character's parts should come from: the shape decoder's, or carried over from the body fitted to it.

The parts do two jobs. Test-time training's volume term holds pairs of points inside one part at
their rest distance (a forearm stays rigid), and M reads each point's part probabilities beside the
decoder's embedding (:meth:`zpt_lib.nets.PoseField.features`). The shipped decoder reads A-posed
characters badly (``benchmarks/shape_rests.py``: parts 66% against 92% at a T-pose); on the real
suite its parts are 30% right, and on some characters nearly every vertex is "spine", so the
volume term holds the arms to the chest. The joint fit (``zpt_lib.joint_fit``) already covers the
mesh with the rigged driving body at the character's rest; its parts can be carried over
(:func:`zpt_lib.joint_fit.carried_parts`). Each variant poses the same pairs with the shipped
models, fitted joints and M's weights (today's default), after the shipped test-time training:

* ``field``: the decoder's parts everywhere (today's);
* ``ttt``: the carried parts in test-time training's volume term;
* ``features``: the carried part probabilities in M's features (in place of the decoder's);
* ``both``: both.

Pools as ``benchmarks/joint_fit.py``: the two real shape-training characters posed by their own rigs
(rest known) and re-posed into A-poses (``real-rested``, the rest estimated), 12 game-like, 12
stylized, 12 clothed validation characters, 8 validation clip frames. The test pools and the real
suite are not read. Part accuracy (against each character's GT parts; the real ones' from their
rigs, as ``zpt_lib.evaluate.real_characters`` makes them) is reported per pool for both sources.

The rule, fixed before the run (session 27): ``benchmarks/skin_weights.py``'s round 3 (a variant is
admissible when on each generated pool the upper end of its paired PMD difference interval stays
below +10% of the field's PMD, on the real pools its PMD is lower on every character, and on every
pool the lower end of its paired ELS difference interval is above -0.01); the chosen variant is the
admissible one with the lowest mean over the pools' mean PMDs; none admissible: the decoder's parts stay.

The second question (``--sources``, its rule written before it ran, after the first run had
shown the carried parts better on the real pools and worse on the game-like one): which parts are
most often right, with no posing: the decoder's, the carried ones, their mean, or their product
(:func:`part_sources`). A source is admissible when on every pool the lower end of its paired
part-accuracy difference against the decoder's is above -1 point (:data:`SOURCE_MARGIN`); the
chosen one is the admissible one with the highest mean over the pools; none: the decoder's stay.

    python benchmarks/carried_parts.py [--characters 12] [--frames 8]
    python benchmarks/carried_parts.py --sources [--characters 12]

``--sources --bones`` (round 2, session 31) adds parts read off the fitted skeleton instead of a body's
surface: bone heat's weights from the fitted joints, with the visibility test
(:func:`zpt_lib.joint_fit.heat_weights`, ``visible=True``), merged into the parts by bone name
(``bones``; a held sword heated by the hand's bones, a helmet by the head's), and their mean and product
with the decoder's (``decoder + bones``, ``decoder x bones``). The same rule, written before the run.
Session 31 (1.5 minutes, the fits cached): none admissible, the decoder's parts stay. The bones alone are right
less often on every generated pool (game-like 63.3%, stylized 79.2%, clothed 76.7%, against 76.4 / 92.2 /
94.5: GT parts come from skin weights, whose borders are not where the nearest bone changes) and more often on
the witch (58.8% -> 88.6%; the adventurer 88.3% -> 70.5%); the product comes nearest: real +4.4 [-0.3, +9.1],
A-posed real +4.1 [+0.1, +9.3], stylized +0.3 [+0.2, +0.4], clothed 0.0, but game-like +0.2 [-1.4, +1.8], its
lower end past the -1 point margin.

Round 3 (session 32): bone heat with its two changes (``zpt_lib.joint_fit.heat_weights``' defaults: leaves run to
the surface, closed pieces that hold some bones are heated by those and the bones no piece holds), the same
sources and rule: ``--sources --bones --record carried_parts_sources_held`` (2 minutes). A first run
(``carried_parts_sources_held_open_pieces.json``) had the piece rule on open pieces too, and the witch's bones'
parts fell 88.6% -> 55.2% (her robe, an open shell, read as holding only the torso's bones): the rule now skips
open pieces, and lets in the bones no piece holds (for the A-posed adventurer, whose torso piece's fitted arm
bones run outside it), and the run was repeated. **``decoder x bones`` is admissible and chosen** (mean of the
pools 84.6% against the decoder's 79.7%): game-like 76.4% -> 92.1% (+15.8 [+9.6, +22.1]), real 73.6% -> 78.0%
(+4.4 [-0.2, +9.1]; the witch 58.8 -> 67.9, the adventurer 88.3 -> 88.1), A-posed real +4.0 [+0.0, +9.3],
stylized +0.3 [+0.2, +0.4], clothed +0.0 [-0.2, +0.3]. The bones alone are right more often on the game-like
pool's boxes (82.6%) but less often on the smooth ones (stylized -11.7, clothed -16.9): GT parts follow skin
weights, whose borders are not where the nearest bone changes. ``prepare(..., parts="bones")`` makes these parts.

Its posed question (round 3, written before the run): do the chosen parts in test-time training's volume term
(``--source bones``: variant ``ttt``, M's features unchanged, which is what ``parts="bones"`` changes) keep the
poses? Judged by the first question's rule above; admissible: it goes to the test suites as a gate before it
becomes a default. ``--source bones --record carried_parts_bones``.
Result (``carried_parts_bones.json``, 2-core AMD EPYC, 42 characters, 8 frames, 14 minutes): **not admissible**:
no pose moves measurably (real -0.02 [-0.04, -0.00], lower on 2 of 2; A-posed real +0.00 [-0.00, +0.00], lower
on 2 of 4, the rest level; game-like -0.01 [-0.02, -0.00]; stylized and clothed within +-0.01; ELS level
everywhere): as in session 27, the volume term moves little. The skeleton's parts stay an option.

Round 4 (session 34, ``--sources --bones --aposed --record carried_parts_sources_trust``): when to trust the
skeleton over the decoder. On the real Knight the decoder is confidently wrong (6.6% right), the bones alone are
right on 51.7% and their product on 20.6%; ``benchmarks/aposed_parts.py`` found the same on A-posed copies of the
game-like validation characters (34.3 / 61.9 / 41.9%), and the decoder's top probability does not flag it. Where the
decoder and the bones disagree might: :func:`zpt_lib.parts.parts_trusting_bones` keeps the decoder's parts unless its most likely part
and the bones' agree on fewer than a share ``below`` of the vertices, and then takes the bones' alone
(``trust bones below 0.4``, ``0.5``, ``0.6``). The product (round 3's ``decoder x bones``) went through the test
suites in session 33 and failed the gate there (clothed parts -0.3, the rig's game-like PMD +0.09), so it is shown
here but not a candidate: this round changes only the characters the decoder misreads. Pools: round 3's, and with
``--aposed`` A-posed copies (``benchmarks.aposed_parts.a_posed``: arms 60, elbows 15, thighs and knees 8) of the
game-like and stylized validation characters (``game-aposed``, ``stylized-aposed``). The rule, written before the
run: a trust variant is admissible when on every pool the lower end of its paired part-accuracy difference against
the decoder's is above -1 point (:data:`SOURCE_MARGIN`) and on no pool is its whole interval below zero (the gate's
"no suite measurably lower"); the chosen one is the admissible one with the highest mean over the pools; none: the
decoder's stay and nothing goes to the test suites.
Result (``carried_parts_sources_trust.json``, 2-core AMD EPYC, 12 characters a generated pool, 5 minutes): all
three admissible, **``trust bones below 0.6`` chosen** (mean of the pools 80.5% against the decoder's 67.7%; 0.5:
76.7, 0.4: 74.4): game-aposed 32.4% -> 59.8% (+27.3 [+21.1, +33.4]), stylized-aposed 42.6 -> 76.6 (+34.0 [+22.3,
+43.9]), real-rested 62.1 -> 69.9 (+7.8 [+0.0, +15.6]), real 73.6 -> 88.5 (the witch's bones taken, 58.8 -> 88.6;
the adventurer's decoder kept), game-like 76.4 -> 82.1 (+5.7 [+0.0, +11.9]), stylized and clothed unchanged (no
character switched). The product stays far behind on the A-posed pools (39.6, 47.0): the Knight's pattern. The
parts carried from the fitted body would be better still on stylized-aposed (82.4%) but not on the game-like pool
(-8.7). ``prepare(parts="auto")`` is this rule (:func:`zpt_lib.parts.parts_trusting_bones`); its gate on the test
suites is in ``benchmarks/eval_compare.py``.

Round 5 (session 35, ``--sources --bones --aposed --arms --characters 40 --record carried_parts_sources_arms``): on
the whole validation pools (40 characters each) round 4's rule costs 5 T-posed game-like characters 30-37 points
(``benchmarks/trust_signals.py``, ``trust_signals_40.json``), the test suites' pattern. Their fitted joints are within
0.04 of GT's (hips, spine, upper legs); what fails is a separate piece of about 3000 vertices GT gives wholly to the
chest (a long breastplate) and bone heat hands mostly to the hips and upper legs, while the arms agree. So the
agreement is read where the skeleton is reliable and the decoder's failure shows: on the vertices the bones put in
a shoulder, an arm or a hand (:func:`zpt_lib.parts.parts_trusting_bones`, ``on="arms"``; ``trust arms below 0.5``,
``0.6``, ``0.7``), beside round 4's three on the whole mesh. The rule, written before the run: round 4's (admissible
when on every pool the lower end of the paired part-accuracy difference against the decoder's is above -1 point
and on no pool is the whole interval below zero; the admissible one with the highest mean over the pools), all six
candidates. If the chosen one is not round 4's 0.6 on the mesh it goes through the gate on the test suites
(``benchmarks/eval_compare.py``) before ``parts="auto"`` changes.
Result (``carried_parts_sources_arms.json``, 2-core AMD EPYC, 206 characters, 2 minutes, the fits cached): **``trust
arms below 0.5`` chosen**, the only admissible one (mean of the pools 79.5% against the decoder's 68.0%): game-like
78.0% -> 79.8% (+1.8 [+0.0, +3.9]), game-aposed 33.4 -> 59.5 (+26.0 [+19.8, +33.0]), stylized-aposed 44.3 -> 72.9
(+28.7 [+21.6, +35.4]), stylized 91.1 -> 92.4 (+1.3 [+0.0, +4.0]), clothed 93.5 -> 93.4 (-0.1 [-0.3, +0.0]), real
73.6 -> 88.5 and real-rested 62.1 -> 69.9 (as round 4's). Round 4's 0.6 on the mesh is not admissible on the whole
pools (game-like +0.6 [-4.6, +5.8]); 0.6 and 0.7 on the arms gain more on the game-like pool (+4.2 [+0.9, +7.6],
+4.7) but cost a few stylized characters (lower ends -1.7, -2.1). ``prepare(parts="auto")`` is now this rule
(:data:`zpt_lib.parts.BONE_TRUST_ON`, :data:`zpt_lib.parts.BONE_TRUST_BELOW`).

Results: ``benchmarks/results/carried_parts.json`` and ``carried_parts_sources.json`` (``--record`` another name;
round 2: ``carried_parts_sources_bones.json``).
Session 27 (2-core AMD EPYC, 12 characters per generated pool, 8 frames): no variant is admissible and no PMD moved
measurably: on the real pools the carried part probabilities in M's features are lower on 1 of 2 (3.55 -> 3.31,
-0.25 [-0.51, +0.01]) and on the A-posed real copies level (5.10 -> 5.09); on the generated pools every paired
interval is within +-0.07. M reads the decoder's embedding, not its part probabilities, and the volume term moves
little. The parts themselves: the carried ones are right more often on the real pools (73.6% -> 82.2%, A-posed
62.1% -> 73.4%, +11.3 [+5.3, +19.3]) and less often on the game-like one (76.4% -> 67.7%, -8.7 [-12.6, -5.7]:
chibi heads, mechs and big weapons lie far from any human body), stylized -1.1, clothed -1.5; the mean and the
product of the two sources are not admissible either (game-like -6.9 and -2.6 [-4.4, -0.7]). The decoder's parts stay.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402
from benchmarks.joint_fit import MARGIN, judged, print_verdict, summary, validation_cases  # noqa: E402
from benchmarks.skin_weights import ELS_MARGIN  # noqa: E402

VARIANTS = ("ttt", "features", "both")
#: ``--sources``: a part source is admissible when on every pool the lower end of its paired
#: part-accuracy difference against the decoder's is above minus this many points (the margin of
#: ``benchmarks/shape_fit.py``).
SOURCE_MARGIN = 1.0


def with_parts(subject, parts, probabilities, in_ttt: bool, in_features: bool):
    """``subject`` with the carried ``parts`` (N,) in test-time training and/or their
    ``probabilities`` (N, P) in M's features (the features' last P columns are the part probabilities)."""
    from dataclasses import replace

    import torch

    features = subject.features
    if in_features:
        features = features.clone()
        features[:, -probabilities.shape[1]:] = torch.as_tensor(probabilities)
    return replace(subject, parts=parts if in_ttt else subject.parts, features=features)


def part_sources(decoder_probabilities, carried_probabilities) -> dict:
    """The part per vertex (N,) from each source: the decoder's, the carried ones, their mean and
    their product (each vertex's most likely part under both; the carried votes smoothed so that a
    part no nearby body vertex has is unlikely, not ruled out)."""
    d, c = np.asarray(decoder_probabilities), np.asarray(carried_probabilities)
    return {"decoder": d.argmax(1), "carried": c.argmax(1), "mean": (d + c).argmax(1),
            "product": (d * (c + 0.05)).argmax(1)}


def skeleton_heat(models, character, ready):
    """Bone heat's weights (N, J) on a prepared character's fitted joints, with the visibility test
    (the round-2 and round-3 source, as ``prepare(..., parts="bones")`` makes them)."""
    from zpt_lib.joint_fit import heat_weights

    return heat_weights(character.vertices, character.faces, ready.joint_fit.joints, models.prior.config.parents,
                        visible=True)


def bone_sources(decoder, heat, joint_names) -> dict:
    """Round 2's sources from the decoder's part probabilities (N, P) and bone heat's weights (N, J):
    the bones' parts, the mean of the two, and their product (:func:`zpt_lib.parts.parts_with_bones`)."""
    from zpt_lib.parts import bone_part_matrix, parts_with_bones

    d, b = np.asarray(decoder), np.asarray(heat) @ bone_part_matrix(joint_names)
    return {"bones": b.argmax(1), "decoder + bones": (d + b).argmax(1),
            "decoder x bones": parts_with_bones(d, heat, joint_names)}


#: round 4's candidates: the share of the vertices below which the decoder and the bones disagree too much
TRUST_BELOW = (0.4, 0.5, 0.6)
#: round 5's: the share read on the arms alone (``--arms``)
TRUST_ARMS_BELOW = (0.5, 0.6, 0.7)


def aposed_cases(characters: int) -> list:
    """``(pool, bare character, GT parts)``: A-posed copies of the game-like and stylized validation
    characters (:func:`benchmarks.aposed_parts.a_posed`), round 4's extra pools."""
    from benchmarks.aposed_parts import a_posed
    from benchmarks.shape_fit import validation_characters

    return [(f"{pool}-aposed", a_posed(character), character.parts)
            for pool, kind in (("game", "game"), ("stylized", "human"))
            for character in validation_characters(characters, kind)]


def decoder_probabilities(models, ready):
    """The decoder's part probabilities (N, P) at a prepared character's vertices (M reads them)."""
    from zpt_lib.pipeline import decoder_part_probabilities

    return decoder_part_probabilities(ready.subject, models)


def gt_parts(character, real_parts: dict):
    """The GT part per vertex: a generated character's own; a real one's (or its re-rested copy's:
    the same vertices) from its rig."""
    if character.parts is not None:
        return character.parts
    return next(parts for name, parts in real_parts.items() if character.name.startswith(name))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--sources", action="store_true",
                        help="the second question: which source's parts are most often right (no posing)")
    parser.add_argument("--bones", action="store_true", help="with --sources: the bone-heat sources too (round 2)")
    parser.add_argument("--aposed", action="store_true",
                        help="with --sources --bones: round 4, the A-posed pools and the trust-the-bones candidates")
    parser.add_argument("--arms", action="store_true",
                        help="with --sources --bones --aposed: the agreement read on the arms too (round 5)")
    parser.add_argument("--source", choices=["carried", "bones"], default="carried",
                        help="the posed question's parts: carried from the fitted body, or (round 3) the decoder's "
                             "narrowed by the fitted skeleton's (zpt_lib.parts.parts_with_bones), in TTT only")
    parser.add_argument("--record", default=None, help="default: carried_parts, or carried_parts_sources(_bones)")
    args = parser.parse_args(argv)
    if args.sources:
        return main_sources(args)
    args.record = args.record or "carried_parts"
    variants = VARIANTS if args.source == "carried" else ("ttt",)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E
    from zpt_lib.joint_fit import carried_parts
    from zpt_lib.metrics import els, part_accuracy, pmd
    from zpt_lib.parts import parts_with_bones
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.train import REAL_SHAPE_TRAINING
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    models = load_models()
    n_parts = models.shape.config.n_parts
    real_parts = {c.name: c.parts for c in E.real_characters(REAL_SHAPE_TRAINING)}
    cases, codes = validation_cases(args.characters, args.frames, models.prior)
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        ready = prepare(E.without_rig(character), models)  # the default: fitted joints, M's weights
        fitted = ready.joint_fit  # the body prepare fitted
        probabilities, parts = carried_parts(character.vertices, fitted.body_vertices, models.driving_body.parts,
                                             n_parts)
        if args.source == "bones":  # what prepare(..., parts="bones") gives
            parts = parts_with_bones(decoder_probabilities(models, ready), skeleton_heat(models, character, ready),
                                     models.prior.config.joint_names)
        given = ready.pose_codes(codes, models.prior) if given is None else given
        truth_parts = gt_parts(character, real_parts)
        row = {"pool": pool, "character": character.name,
               "part_accuracy": {"decoder": part_accuracy(ready.parts, truth_parts),
                                 args.source: part_accuracy(parts, truth_parts)}}
        found = {"field": (False, False), "ttt": (True, False), "features": (False, True), "both": (True, True)}
        found = {k: v for k, v in found.items() if k in ("field", *variants)}
        for name, (in_ttt, in_features) in found.items():
            subject = with_parts(ready.subject, parts, probabilities, in_ttt, in_features)
            params = fine_tune(models.field, subject, models.driving_body, given, TTTConfig.for_category("human"))[0]
            posed = deform_with(models.field, subject, given, params)
            row[name] = {"pmd": pmd(posed, truth), "els": els(posed, truth, character.faces), "joint_error": 0.0}
        row["rig"] = dict(row["field"], note="no rig variant here: the field's, for the summary's table")
        rows.append(row)
        tqdm.write(f"{pool:11s} {character.name[:30]:30s} parts {row['part_accuracy']['decoder']:5.1f} -> "
                   f"{row['part_accuracy'][args.source]:5.1f}  " + " ".join(f"{k} {row[k]['pmd']:6.2f}" for k in found))
    pools = summary(rows, list(variants))
    verdict = judged(pools, list(variants), rows, ELS_MARGIN)
    parts_by_pool = {pool: {source: float(np.mean([r["part_accuracy"][source] for r in rows if r["pool"] == pool]))
                            for source in ("decoder", args.source)} for pool in pools}
    written = record(args.record, {"frames": args.frames, "characters_per_pool": args.characters,
                                   "torch_threads": torch.get_num_threads(), "variants": list(variants),
                                   "margin": MARGIN, "els_margin": ELS_MARGIN, "part_accuracy": parts_by_pool,
                                   "pools": pools, "verdict": verdict, "rows": rows})
    print_verdict(pools, list(variants), verdict, width=9)
    for pool, p in parts_by_pool.items():
        print(f"part accuracy {pool:11s} decoder {p['decoder']:5.1f}%  {args.source} {p[args.source]:5.1f}%")
    print("wrote", written)
    return 0


def main_sources(args) -> int:
    """Part accuracy of each of :func:`part_sources` on every validation pool, judged by
    :data:`SOURCE_MARGIN`'s rule."""
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E
    from zpt_lib.joint_fit import carried_parts
    from zpt_lib.metrics import bootstrap_interval, paired_difference, part_accuracy
    from zpt_lib.parts import parts_trusting_bones
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.train import REAL_SHAPE_TRAINING

    models = load_models()
    real_parts = {c.name: c.parts for c in E.real_characters(REAL_SHAPE_TRAINING)}
    cases, _ = validation_cases(args.characters, args.frames, models.prior)
    cases = [(pool, character, gt_parts(character, real_parts)) for pool, character, *_ in cases]
    cases += aposed_cases(args.characters) if args.aposed else []
    names = models.prior.config.joint_names
    rows = []
    for pool, character, truth in tqdm(cases, desc="characters", unit="character"):
        ready = prepare(E.without_rig(character), models)
        fitted = ready.joint_fit
        carried, _ = carried_parts(character.vertices, fitted.body_vertices, models.driving_body.parts,
                                   models.shape.config.n_parts)
        decoder = decoder_probabilities(models, ready)
        found = part_sources(decoder, carried)
        if args.bones:
            heat = skeleton_heat(models, character, ready)
            found.update(bone_sources(decoder, heat, names))
            if args.aposed:
                found.update({f"trust bones below {b:g}": parts_trusting_bones(decoder, heat, names, b)[0]
                              for b in TRUST_BELOW})
            if args.arms:
                found.update({f"trust arms below {b:g}": parts_trusting_bones(decoder, heat, names, b, on="arms")[0]
                              for b in TRUST_ARMS_BELOW})
        rows.append({"pool": pool, "character": character.name, **{k: part_accuracy(p, truth) for k, p in found.items()}})
        tqdm.write(f"{pool:11s} {character.name[:28]:28s} " + "  ".join(f"{k} {rows[-1][k]:5.1f}" for k in found))
    sources = [k for k in rows[0] if k not in ("pool", "character")]
    pools = {}
    for pool in dict.fromkeys(r["pool"] for r in rows):
        per = [r for r in rows if r["pool"] == pool]
        pools[pool] = {k: {"part_accuracy": float(np.mean([r[k] for r in per])),
                           "interval": list(bootstrap_interval([r[k] for r in per])),
                           "vs_decoder": paired_difference([r[k] for r in per], [r["decoder"] for r in per])}
                       for k in sources}
    candidates = [k for k in sources if k.startswith("trust")] if args.aposed else [k for k in sources if k != "decoder"]
    verdicts = {k: {"admissible": all(pools[p][k]["vs_decoder"]["interval"][0] > -SOURCE_MARGIN
                                      and (not args.aposed or pools[p][k]["vs_decoder"]["interval"][1] >= 0)
                                      for p in pools),
                    "mean_of_pools": float(np.mean([pools[p][k]["part_accuracy"] for p in pools]))}
                for k in candidates}
    admissible = [k for k, v in verdicts.items() if v["admissible"]]
    chosen = max(admissible, key=lambda k: verdicts[k]["mean_of_pools"]) if admissible else "decoder"
    written = record(args.record or ("carried_parts_sources_bones" if args.bones else "carried_parts_sources"), {
        "characters_per_pool": args.characters, "sources": sources, "margin_points": SOURCE_MARGIN,
        "rule": f"admissible when on every pool the lower end of the paired part-accuracy difference against the "
                f"decoder's is above -{SOURCE_MARGIN} points"
                + (" and on no pool is its whole interval below zero (candidates: the trust variants)" if args.aposed
                   else "") + "; the admissible one with the highest mean over the pools' part accuracies; none: the "
                "decoder's", "pools": pools, "verdicts": verdicts, "candidates": candidates,
        "chosen": chosen, "rows": rows})
    for pool, entry in pools.items():
        print(f"{pool:11s} " + "  ".join(f"{k} {v['part_accuracy']:5.1f} ({v['vs_decoder']['mean']:+.1f} "
                                         f"[{v['vs_decoder']['interval'][0]:+.1f}, {v['vs_decoder']['interval'][1]:+.1f}])"
                                         for k, v in entry.items()))
    for k, v in verdicts.items():
        print(f"{k:8s} admissible {v['admissible']}, mean of the pools {v['mean_of_pools']:.1f}")
    print(f"decoder: mean of the pools {np.mean([pools[p]['decoder']['part_accuracy'] for p in pools]):.1f}; "
          f"chosen: {chosen}")
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
