"""The rested models' test-time training (#18 item 2): do other TTT settings give back the ELS
that routing missed its rule by?

Routing (``prepare(route=True)``, session 38) reads a human whose estimated rest turns a limb with
the rested models (``checkpoints/rested``), tuned by the humans' TTT defaults, which were swept for
the shipped field on T-posed characters. Judged by ``rest_training.py`` (``rest_training_routed.json``)
it lowered the A-posed copies' PMD (-2.12 [-3.61, -0.80]) but its ELS difference, +0.002 [-0.0035,
+0.0096], reached below the rule's -0.002: on most routed copies the rested field's surface was a
little rougher (0.001-0.02) than the shipped field's.

Copies: those of ``rest_training.py`` (stylized validation characters, each at a drawn rest and at its
T-pose, normalised as a loaded file is), of which only the *routed* ones are scored (the shipped
estimate turns a limb of a body a human fits, so ``prepare(route=True)`` reads them with the rested
models). Each is posed to validation clip frames with the rested models under each setting (TTTConfig
fields over the humans' defaults; ``null``: no TTT) and, for reference, with the shipped models and
the rest undone (``shipped_estimate``, the routing rule's reference).

The rule, fixed before the run: a setting replaces the rested models' defaults when, over the routed
copies, its paired ELS difference against the defaults has its 95% interval above zero and its paired
PMD difference's upper end is within +1% of the defaults' PMD; of those, the highest mean ELS. A
chosen setting is then judged as routing was, by ``rest_training.py``'s rule, on characters this
sweep did not see.

    python benchmarks/rested_ttt.py [--skip 60] [--characters 24] [--frames 4] [--record rested_ttt] ['{"w_edge": 0.01}' ...]

Result (session 39, validation characters 60-83, 20 routed copies): ``benchmarks/results/rested_ttt.json``: none
passes (``{"w_edge": 0.01, "steps": 10}`` raises ELS, +0.0022 [+0.0001, +0.0044], but costs PMD past the margin,
+0.029 [+0.002, +0.055]); the defaults stay. On these copies the rested models' ELS was above the shipped models'
(+0.006 [+0.0015, +0.0109]).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

MARGINS = {"pmd_share": 0.01, "els": 0.0}
CANDIDATES = [{"w_edge": 0.01}, {"w_edge": 0.03}, {"w_edge": 0.01, "steps": 10}, {"w_volume": 0.2}, None]
REFERENCE = "shipped_estimate"


def scores(prepared, codes, truth, faces, change, models=None) -> tuple:
    """(mean PMD, mean ELS) of a prepared copy posed by ``codes`` under TTT defaults + ``change``
    (None: no TTT)."""
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import transfer
    from zpt_lib.ttt import TTTConfig

    config = None if change is None else TTTConfig.for_category("human", **change)
    posed = transfer(prepared, codes, ttt=change is not None, models=models, ttt_config=config, frame="normalised")
    return float(pmd(posed, truth)), float(els(posed, truth, faces))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=24)
    parser.add_argument("--skip", type=int, default=60, help="leave out the first SKIP validation characters")
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--record", default="rested_ttt", help="record name under benchmarks/results/")
    parser.add_argument("settings", nargs="*", help="JSON objects of TTTConfig fields, or null (no TTT)")
    args = parser.parse_args(argv)
    from tqdm.auto import tqdm

    from benchmarks.rest_estimate import drawn_rests, rested_copy
    from benchmarks.ttt_sweep import validation_pairs
    from zpt_lib.metrics import paired_difference
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    settings = [{}] + [json.loads(s) for s in args.settings] if args.settings else [{}] + CANDIDATES
    shipped = load_models()
    characters, rotations = validation_pairs(args.skip + args.characters, args.frames)
    characters = characters[args.skip:]
    codes = encode(shipped.prior, rotations)
    rows = []
    for character, kind, angles in tqdm(drawn_rests(characters), total=2 * len(characters), desc="rested copies"):
        bare, transform = rested_copy(character, angles, f"{character.name}_{kind}")
        routed = prepare(bare, shipped, rest="estimate", route=True)
        if routed.meta["models"] != "rested":
            continue
        truth = transform.to_normalised(pose_character(character, rotations).reshape(-1, 3)).reshape(
            len(rotations), -1, 3)
        row = {REFERENCE: scores(prepare(bare, shipped, rest="estimate"), codes, truth, bare.faces, {}, shipped)}
        row.update({json.dumps(s): scores(routed, codes, truth, bare.faces, s) for s in settings})
        rows.append({"character": character.name, "rest": kind, "angles": angles, "scores": row})
    names = [REFERENCE] + [json.dumps(s) for s in settings]

    def column(name, i):
        return [r["scores"][name][i] for r in rows]

    default = json.dumps({})
    summary = {}
    for name in names:
        vs = {ref: {m: paired_difference(column(name, i), column(ref, i)) for i, m in enumerate(("pmd", "els"))}
              for ref in (default, REFERENCE)}
        good = (name not in (default, REFERENCE, "null")
                and vs[default]["els"]["interval"][0] > MARGINS["els"]
                and vs[default]["pmd"]["interval"][1] <= MARGINS["pmd_share"] * np.mean(column(default, 0)))
        summary[name] = {"pmd": float(np.mean(column(name, 0))), "els": float(np.mean(column(name, 1))),
                         "vs_defaults": vs[default], f"vs_{REFERENCE}": vs[REFERENCE], "replaces_defaults": bool(good)}
    passing = [n for n in names if summary[n]["replaces_defaults"]]
    chosen = max(passing, key=lambda n: summary[n]["els"]) if passing else None
    written = record(args.record, {
        "pool": "the routed copies (the shipped estimate turns a limb) of stylized validation characters, each at a "
                "drawn rest (A) and at its T-pose (T), x validation clip frames",
        "characters": args.characters, "skipped": args.skip, "frames": args.frames, "routed_copies": len(rows),
        "rule": "a setting replaces the rested models' TTT defaults when its paired ELS difference against them is "
                "above zero (95% interval) and its PMD difference's upper end within +1% of their PMD; the highest "
                "mean ELS of those that pass",
        "summary": summary, "passing": passing, "chosen": chosen, "per_copy": rows})
    print(f"{len(rows)} routed copies")
    print(f"{'setting':40s} {'PMD':>6s} {'ELS':>7s}   vs defaults: PMD, ELS          vs {REFERENCE}: PMD, ELS")
    for name, s in summary.items():
        cells = []
        for ref in ("vs_defaults", f"vs_{REFERENCE}"):
            (pl, ph), (el, eh) = s[ref]["pmd"]["interval"], s[ref]["els"]["interval"]
            cells.append(f"[{pl:+.3f}, {ph:+.3f}] [{el:+.4f}, {eh:+.4f}]")
        print(f"{name:40s} {s['pmd']:6.3f} {s['els']:7.4f}   {'   '.join(cells)}")
    print(f"passing: {passing}; chosen: {chosen}")
    print("written", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
