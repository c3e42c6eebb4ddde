"""Where a character's joints should come from: the pose field's, or fitted on its surface, on the validation pools.

The field finds each joint as an attention-weighted mean of the character's surface points; the
joint fit (``zpt_lib.joint_fit``) goes on from the rest estimate's driving body, re-proportions its
segments to cover the mesh, and holds its joints near the field's where the surface does not argue.
Each variant poses the same pairs with the same shipped pose field (no test-time training, so that
the joints are all that differs) and its joints put in, and ``rig`` puts in the character's own
rig's joints (what no method is given: the best joints can do for this field):

* ``real``: the developer set's real characters kept for shape training (``zpt_lib.train.
  REAL_SHAPE_TRAINING``: the shape decoder saw their occupancy, nothing ever read their rigs; they
  have no clips, so they are never in the real suite's pairs), posed by their own rig (its rest known,
  the codes taken relative to it, so that the rest estimate is not what is measured);
* ``real-rested`` (session 26): the same two re-posed by their own rigs into A-poses
  (:data:`REAL_RESTS`) and handed over as bare meshes at that rest, the codes absolute as a clip gives
  them (so the rest estimate runs, as on the real suite, whose characters mostly rest in A-poses);
* ``game``, ``stylized``, ``clothed``: validation characters of those pools, posed by their rigs;

each x frames of validation clips (``benchmarks.ttt_sweep.validation_pairs``). Per character: PMD and
ELS and the joints' mean distance to the rig's; per pool the paired difference (variant - field)
with its 95% bootstrap interval over characters. The test pools and the real suite are not read.

The rule, fixed before the run (session 24): a setting is *admissible* when on each generated pool the
upper end of its PMD difference interval stays below +10% of the field's PMD (the non-inferiority
margin of ``benchmarks/game_training.py``) and on the real characters its PMD is lower on every
one; the chosen setting is the admissible one with the lowest mean over the pools' mean PMDs (each
pool counted once). The fit becomes the default (``zpt_lib.pipeline.prepare(joints="fit")``) only
when a setting is admissible.

    python benchmarks/joint_fit.py [--characters 12] [--frames 8] [--ttt] ['{"w_field": 1.0}' ...]

``--ttt`` (session 25) poses every variant after the shipped test-time training: the rounds above ran
without it, and the carried skin weights (``benchmarks/skin_weights.py``) showed that a choice made
without TTT can undo what TTT does. ``joint_fit_ttt.json`` is that check of the shipped setting.

Round 4 (session 31, for #20's cold start, where the joint fit is about 1.1 s of 6-8): fewer Adam steps,
``'{}' '{"steps": 50}' '{"steps": 30}' --ttt --record joint_fit_steps``. Its rule, fixed before the run: a
shorter fit replaces the shipped one when, on every pool, the 95% paired interval of its PMD difference
against the shipped fit (the ``{}`` variant) has its upper end below +1% of the shipped fit's PMD and that of
its ELS difference its lower end above -0.002 (the margins of ``benchmarks/shape_fit.py`` and
``benchmarks/ttt_sweep.py``); of several, the fewest steps (:func:`as_good_as_shipped`). Each fit's seconds
are recorded beside it. Session 31 (2-core AMD EPYC, 12 characters a generated pool, 8 frames, 28 minutes;
``joint_fit_steps.json``): **neither, the 100 steps stay.** 50 steps take 0.69 s a fit against 1.41 s and are
better on the real pools (-0.12 [-0.22, -0.03]; A-posed -0.35 [-1.09, +0.03]) and the stylized one (-0.02), but
the game-like pool's interval reaches +0.50 (+0.18, one character's fit going wrong early) and the clothed one's
+0.027 (past 1% of 1.54); 30 steps (0.44 s) are worse on stylized (+0.06) and clothed (+0.09). That shorter fits
do better on the real characters (30 steps: A-posed -0.81 [-2.30, -0.01]) says the longer fit drifts from the
rest estimate's start where the body covers such meshes badly: a lead for the real pools, not a setting.

Result: ``benchmarks/results/joint_fit.json`` (``--record`` another name).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

MARGIN = {"generated_pmd_share_below": 0.10}
POOLS = ("real", "real-rested", "game", "stylized", "clothed")
#: The rests of the ``real-rested`` pool (degrees, :func:`zpt_lib.rest.rest_rotations`): upper arms
#: 40 and 60 degrees below horizontal, elbows, thighs and knees a little bent, as the real suite's
#: characters rest (the Knight's arms 79 degrees down, the astronauts' about 45).
REAL_RESTS = ({"arms": 40.0, "elbows": 10.0, "thighs": 4.0, "knees": 5.0},
              {"arms": 60.0, "elbows": 15.0, "thighs": 8.0, "knees": 8.0})


def validation_cases(characters: int, frames: int, prior) -> list:
    """(pool, character, GT posed (T, N, 3), codes the field is given (T, latent) or None: relative to the
    estimated rest, the rig's joints (J, 3)) for every pool."""
    from benchmarks.shape_fit import validation_characters
    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib import evaluate as E
    from zpt_lib.config import REALDATA
    from zpt_lib.io import load_character
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character
    from zpt_lib.train import REAL_SHAPE_TRAINING

    _, rotations = validation_pairs(1, frames)
    codes = encode(prior, rotations)
    cases = []
    for name in REAL_SHAPE_TRAINING:
        character = load_character(REALDATA / name)
        targets = E.rig_rest_targets(character, prior)
        truth = E.gt_rig_by_code(character, codes, prior, targets, rest_known=True)
        cases.append(("real", character, truth, E.rest_relative_codes(prior, codes, targets),
                      E.rig_joints(character, prior, targets)))
        for angles in REAL_RESTS:  # the codes absolute (None): the rest is estimated, as on the real suite
            rested, rested_truth, rested_joints = rested_real(character, truth, prior, targets, angles)
            cases.append(("real-rested", rested, rested_truth, None, rested_joints))
    for pool, kind in (("game", "game"), ("stylized", "human"), ("clothed", "clothed")):
        for character in validation_characters(characters, kind):
            cases.append((pool, character, pose_character(character, rotations), None, character.joints))
    return cases, codes


def rested_real(character, truth, prior, targets, angles: dict):
    """A real character re-posed by its own rig into the rest ``angles``, as a bare mesh normalised as
    a loaded file is; the GT ``truth`` (T, N, 3, its own normalised frame) and its rig's joints at
    that rest, both in the new frame: ``(character, truth, joints (J, 3))``."""
    from zpt_lib import evaluate as E
    from zpt_lib.character import Character
    from zpt_lib.geometry import normalise
    from zpt_lib.rest import rest_rotations

    rotations = rest_rotations(list(prior.config.joint_names), **angles)[None]
    rested, joints = E.gt_rig_posed(character, rotations, prior, targets, rest_known=True, with_joints=True)
    vertices, transform = normalise(rested[0].astype(np.float32))
    name = f"{character.name}_arms{angles['arms']:g}"
    return (Character(vertices, character.faces, name=name), transform.to_normalised(truth).astype(np.float32),
            transform.to_normalised(joints[0]).astype(np.float32))


def posed_with_joints(field, subject, codes, joints, driving_body=None) -> np.ndarray:
    """The field's pose of ``subject`` with ``joints`` (J, 3) put in: no test-time training or, given
    the ``driving_body``, after the shipped one (``--ttt``: what every pose gets from ``transfer``)."""
    from dataclasses import replace

    import torch

    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    subject = replace(subject, joints=torch.as_tensor(np.asarray(joints, np.float32))[None])
    params = None if driving_body is None else \
        fine_tune(field, subject, driving_body, codes, TTTConfig.for_category("human"))[0]
    return deform_with(field, subject, codes, params)


def summary(rows: list, variants: list) -> dict:
    from zpt_lib.metrics import bootstrap_interval, paired_difference

    out = {}
    for pool in POOLS:
        per = [r for r in rows if r["pool"] == pool]
        if not per:
            continue
        field_pmd = float(np.mean([r["field"]["pmd"] for r in per]))
        out[pool] = {"characters": len(per)}
        for v in ["field", *variants, "rig"]:
            values = [r[v]["pmd"] for r in per]
            entry = {"pmd": float(np.mean(values)), "pmd_interval": list(bootstrap_interval(values)),
                     "els": float(np.mean([r[v]["els"] for r in per])),
                     "joint_error": float(np.mean([r[v]["joint_error"] for r in per]))}
            if v not in ("field", "rig"):
                entry["vs_field"] = paired_difference(values, [r["field"]["pmd"] for r in per])
                entry["lower_on"] = int(sum(r[v]["pmd"] < r["field"]["pmd"] for r in per))
                entry["vs_field_share"] = entry["vs_field"]["interval"][1] / field_pmd
            out[pool][v] = entry
    return out


def els_judged(pools: dict, rows: list, variants: list, margin: float) -> dict:
    """Per variant and pool the paired ELS difference (variant - field), and whether every pool's
    interval has its lower end above ``-margin`` (the ELS clause of ``benchmarks/skin_weights.py --ttt``)."""
    from zpt_lib.metrics import paired_difference

    out = {}
    for v in variants:
        per_pool = {}
        for pool in pools:
            per = [r for r in rows if r["pool"] == pool]
            per_pool[pool] = paired_difference([r[v]["els"] for r in per], [r["field"]["els"] for r in per])
        out[v] = {"pools": per_pool, "ok": all(d["interval"][0] > -margin for d in per_pool.values())}
    return out


def judged(pools: dict, variants: list, rows: list | None = None, els_margin: float | None = None) -> dict:
    """Per variant: admissible under the rule, and the mean over the pools' mean PMDs; the chosen one.
    With ``els_margin`` (and the ``rows``) a variant must also pass :func:`els_judged`'s ELS clause."""
    els = None if els_margin is None else els_judged(pools, rows, variants, els_margin)
    verdicts = {}
    for v in variants:
        generated = [p for p in pools if not p.startswith("real")]
        ok = all(pools[p][v]["vs_field_share"] < MARGIN["generated_pmd_share_below"] for p in generated)
        for real in (p for p in pools if p.startswith("real")):
            ok = ok and pools[real][v]["lower_on"] == pools[real]["characters"]
        ok = ok and (els is None or els[v]["ok"])
        verdicts[v] = {"admissible": bool(ok), "mean_of_pools": float(np.mean([pools[p][v]["pmd"] for p in pools]))}
    admissible = [v for v in variants if verdicts[v]["admissible"]]
    chosen = min(admissible, key=lambda v: verdicts[v]["mean_of_pools"]) if admissible else "field"
    verdict = {"variants": verdicts, "chosen": chosen,
               "field_mean_of_pools": float(np.mean([pools[p]["field"]["pmd"] for p in pools]))}
    return verdict if els is None else {**verdict, "els": els}


def print_verdict(pools: dict, variants: list, verdict: dict, width: int, joints: bool = False) -> None:
    """The table of :func:`summary` per pool and variant (PMD, ELS, optionally the joints' error, the
    paired difference against the field's), then each variant's verdict and its ELS clause if any."""
    print(f"\n{'pool':9s} {'variant':{width}s} {'PMD':>6s} {'ELS':>6s}" + (f" {'joints':>7s}" if joints else "")
          + "  vs field")
    for pool, entry in pools.items():
        for v in ["field", *variants, "rig"]:
            m, d = entry[v], entry[v].get("vs_field")
            text = (f"{d['mean']:+.2f} [{d['interval'][0]:+.2f}, {d['interval'][1]:+.2f}], lower on "
                    f"{m['lower_on']}/{entry['characters']}") if d else ""
            print(f"{pool:9s} {v:{width}s} {m['pmd']:6.2f} {m['els']:6.3f}"
                  + (f" {m['joint_error']:7.3f}" if joints else "") + f"  {text}")
    for v, r in verdict["variants"].items():
        print(f"{v:{width}s} admissible {r['admissible']}, mean of the pools {r['mean_of_pools']:.3f}")
        for pool, d in verdict.get("els", {}).get(v, {}).get("pools", {}).items():
            print(f"    ELS {pool:9s} {d['mean']:+.3f} [{d['interval'][0]:+.3f}, {d['interval'][1]:+.3f}]")
    print(f"field: mean of the pools {verdict['field_mean_of_pools']:.3f}; chosen: {verdict['chosen']}")


#: Round 4's margins against the shipped fit: PMD interval upper end below this share of its PMD, ELS
#: interval lower end above minus this.
SHIPPED_MARGIN = {"pmd_share": 0.01, "els": 0.002}


def as_good_as_shipped(rows: list, variants: list, shipped: str = "fit") -> dict:
    """Round 4's rule: per variant and pool the paired PMD and ELS differences against ``shipped``,
    and whether every pool is within :data:`SHIPPED_MARGIN`."""
    from zpt_lib.metrics import paired_difference

    out = {}
    for v in (v for v in variants if v != shipped):
        per_pool, ok = {}, True
        for pool in dict.fromkeys(r["pool"] for r in rows):
            per = [r for r in rows if r["pool"] == pool]
            base = float(np.mean([r[shipped]["pmd"] for r in per]))
            d = {m: paired_difference([r[v][m] for r in per], [r[shipped][m] for r in per]) for m in ("pmd", "els")}
            d["within"] = bool(d["pmd"]["interval"][1] < SHIPPED_MARGIN["pmd_share"] * base
                               and d["els"]["interval"][0] > -SHIPPED_MARGIN["els"])
            ok &= d["within"]
            per_pool[pool] = d
        out[v] = {"pools": per_pool, "as_good": bool(ok),
                  "seconds": float(np.mean([r[v]["seconds"] for r in rows])),
                  "shipped_seconds": float(np.mean([r[shipped]["seconds"] for r in rows]))}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--ttt", action="store_true", help="pose after the shipped test-time training (a check "
                                                            "of the no-TTT rounds' choice through the whole pipeline)")
    parser.add_argument("--record", default="joint_fit")
    parser.add_argument("settings", nargs="*", help="JSON objects of zpt_lib.joint_fit.JOINT_FIT changes "
                                                    "(default: the shipped settings alone)")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib import evaluate as E
    from zpt_lib.joint_fit import JOINT_FIT, fit_joints
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import load_models, prepare

    settings = [json.loads(s) for s in args.settings] or [{}]
    variants = [json.dumps(s) if s else "fit" for s in settings]
    models = load_models()
    cases, codes = validation_cases(args.characters, args.frames, models.prior)
    rows = []
    for pool, character, truth, given, joints_gt in tqdm(cases, desc="characters", unit="character"):
        ready = prepare(E.without_rig(character), models, joints="field")
        given = ready.pose_codes(codes, models.prior) if given is None else given
        field_joints = ready.subject.joints[0].numpy()
        found, seconds = {"field": field_joints, "rig": joints_gt}, {}
        for name, change in zip(variants, settings):  # each from the rest estimate prepare made (humans: always)
            start = time.perf_counter()
            found[name] = fit_joints(character.vertices, character.faces, models.driving_body, models.prior,
                                     ready.rest, field_joints, cache=False, **change).joints
            seconds[name] = time.perf_counter() - start
        row = {"pool": pool, "character": character.name}
        for name, joints in found.items():
            posed = posed_with_joints(models.field, ready.subject, given, joints,
                                      models.driving_body if args.ttt else None)
            row[name] = {"pmd": pmd(posed, truth), "els": els(posed, truth, character.faces),
                         "joint_error": float(np.linalg.norm(np.asarray(joints) - joints_gt, axis=1).mean()),
                         **({"seconds": seconds[name]} if name in seconds else {})}
        rows.append(row)
        tqdm.write(f"{pool:9s} {character.name[:30]:30s} " + " ".join(f"{k} {v['pmd']:6.2f}" for k, v in row.items()
                                                                       if isinstance(v, dict)))
    pools = summary(rows, variants)
    verdict = judged(pools, variants)
    if args.ttt:  # reported, not judged: the shipped setting's ELS through the whole pipeline
        verdict["els"] = els_judged(pools, rows, variants, margin=0.01)
    if "fit" in variants and len(variants) > 1:  # round 4: shorter fits against the shipped one
        verdict["against_shipped"] = against = as_good_as_shipped(rows, variants)
        good = [v for v in variants if v in against and against[v]["as_good"]]
        verdict["shorter_chosen"] = min(good, key=lambda v: json.loads(v).get("steps", 10 ** 6)) if good else "fit"
        for v, entry in against.items():
            print(f"{v}: as good as the shipped fit: {entry['as_good']} ({entry['seconds']:.2f} s a fit against "
                  f"{entry['shipped_seconds']:.2f} s)")
            for pool, d in entry["pools"].items():
                print(f"    {pool:11s} PMD {d['pmd']['mean']:+.3f} [{d['pmd']['interval'][0]:+.3f}, {d['pmd']['interval'][1]:+.3f}]"
                      f"  ELS {d['els']['mean']:+.4f} [{d['els']['interval'][0]:+.4f}, {d['els']['interval'][1]:+.4f}]")
        print("chosen:", verdict["shorter_chosen"])
    written = record(args.record, {"frames": args.frames, "characters_per_pool": args.characters, "ttt": args.ttt,
                                   "torch_threads": torch.get_num_threads(), "shipped": JOINT_FIT,
                                   "settings": dict(zip(variants, settings)), "margin": MARGIN, "pools": pools,
                                   "verdict": verdict, "rows": rows})
    print_verdict(pools, variants, verdict, width=40, joints=True)
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
