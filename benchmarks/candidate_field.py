"""A candidate pose field against the shipped one, the whole method, on the validation pools.

A candidate is a folder with ``pose_human.pt`` and ``driving_body_human.npz`` from ``zpt train pose``
(``shape_human.pt`` too when it was trained on another shape decoder; else the shipped decoder is
used). Both pose the same pairs as ``prepare`` and ``transfer`` do: shape fit, rest estimate, fitted
joints, M's weights, the shipped test-time training. Pools as ``benchmarks/joint_fit.py``: the two real
shape-training characters posed by their own rigs (rest known) and re-posed into A-poses
(``real-rested``, the rest estimated), 12 game-like, 12 stylized, 12 clothed validation characters, 8
validation clip frames. The test pools and the real suite are not read.

The rule, fixed before the first run (session 27), ``benchmarks/skin_weights.py``'s round 3: the
candidate is admissible when on each generated pool the upper end of its paired PMD difference
interval stays below +10% of the shipped PMD, on the real pools its PMD is lower on every character,
and on every pool the lower end of its paired ELS difference interval is above -0.01; only then is it
worth a full evaluation.

First candidate (session 27): the shipped field fine-tuned 1,500 steps on codes fitted to each
training body as to a new character (``zpt train pose --profile full --data data/full --start-from
checkpoints/pose_human.pt --fitted-codes --steps 1500 --out out/experiments/fitted_codes/pose_human.pt``;
log ``checkpoints/logs/experiment_fitted_codes_pose.log``): M is trained on learnt codes and handed fitted
ones, which the decoder reads differently.

    python benchmarks/candidate_field.py --candidate out/experiments/fitted_codes [--characters 12] [--frames 8]

Result: ``benchmarks/results/candidate_field.json`` (``--record`` another name). The first candidate (2-core AMD EPYC;
held-out PMD after its fine-tune 1.52, the shipped field's 1.50) is no measurably different on any pool: real +0.07
[-0.18, +0.32] (lower on 1 of 2), A-posed real +0.03 [-0.09, +0.16], game-like +0.01 [-0.03, +0.05], stylized +0.05
[-0.04, +0.17], clothed +0.04 [-0.02, +0.11]; its ELS is a little higher (+0.001 to +0.002, the intervals above zero
on four pools). Not admissible; the shipped field stays. The checkpoint is not kept.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks._record import record  # noqa: E402
from benchmarks.joint_fit import MARGIN, judged, print_verdict, summary, validation_cases  # noqa: E402
from benchmarks.skin_weights import ELS_MARGIN  # noqa: E402


def posed(models, character, codes, given):
    """``character`` posed as ``prepare`` and ``transfer`` pose it with ``models``: by ``given`` codes
    (already relative to its rest) or, when None, by the absolute ``codes`` taken from its estimated rest."""
    from zpt_lib import evaluate as E
    from zpt_lib.pipeline import prepare
    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    ready = prepare(E.without_rig(character), models)
    codes = ready.pose_codes(codes, models.prior) if given is None else given
    params = fine_tune(models.field, ready.subject, models.driving_body, codes, TTTConfig.for_category("human"))[0]
    return deform_with(models.field, ready.subject, codes, params)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--candidate", required=True, help="folder with pose_human.pt and driving_body_human.npz")
    parser.add_argument("--characters", type=int, default=12, help="characters per generated validation pool")
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--record", default="candidate_field")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS, load_models

    shipped = load_models()
    own_shape = Path(args.candidate) / "shape_human.pt"
    candidate = load_models(args.candidate, shape=own_shape if own_shape.is_file() else
                            Path(DEFAULT_CHECKPOINTS) / "shape_human.pt")
    cases, codes = validation_cases(args.characters, args.frames, shipped.prior)
    rows = []
    for pool, character, truth, given, _ in tqdm(cases, desc="characters", unit="character"):
        row = {"pool": pool, "character": character.name}
        for name, models in (("field", shipped), ("candidate", candidate)):
            out = posed(models, character, codes, given)
            row[name] = {"pmd": pmd(out, truth), "els": els(out, truth, character.faces), "joint_error": 0.0}
        row["rig"] = dict(row["field"], note="no rig variant here: the shipped field's, for the summary's table")
        rows.append(row)
        tqdm.write(f"{pool:11s} {character.name[:30]:30s} shipped {row['field']['pmd']:6.2f}  "
                   f"candidate {row['candidate']['pmd']:6.2f}")
    pools = summary(rows, ["candidate"])
    verdict = judged(pools, ["candidate"], rows, ELS_MARGIN)
    written = record(args.record, {"candidate": str(args.candidate), "frames": args.frames,
                                   "characters_per_pool": args.characters, "torch_threads": torch.get_num_threads(),
                                   "margin": MARGIN, "els_margin": ELS_MARGIN, "pools": pools, "verdict": verdict,
                                   "rows": rows})
    print_verdict(pools, ["candidate"], verdict, width=10)
    print("wrote", written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
