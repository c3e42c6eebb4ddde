"""Choosing ``zpt_lib.shape.FitSchedule`` on the validation pool: quality against seconds.

A new character's shape code is fitted once per character, and on a cold ``zpt transfer`` that fit
is most of the wait (about 2.3 s of 5 on 2 cores), so its schedule is a speed/quality trade. Every
schedule below fits the same stylized *validation* characters (``data_gen.stylized.pool_seeds
("validation")``; the test pool is read only by ``zpt eval``), with the shipped decoder and the
training codes as candidate starts, the disk cache off. Per character and schedule:

* seconds of the whole fit (occupancy samples, code, parts), this machine's torch threads;
* part accuracy against the character's GT parts;
* occupancy IoU on 20,000 held-out samples;
* PMD of M without TTT on 4 validation clip frames (what the code is for downstream).

The rule, fixed before the run: a schedule is *as good as* the current one (``BEFORE``, the
default before rounds 1 and 2; in round 3 ``ROUND_2``, round 2's choice, which ``FitSchedule()``
still is) when the 95% paired bootstrap interval (over characters) of its difference stays within the
margins: part accuracy not lower by more than 1 point, IoU by more than 0.005, PMD not higher by
more than 1% of the current schedule's PMD. The chosen schedule is the fastest one that is as good.

    python benchmarks/shape_fit.py [--characters 16] [--paper] [--round 1|2|3|4|5|6] [--category human|quadruped]
        [--checkpoints FOLDER] [--record NAME]

Round 4 is today's schedule alone: with ``--paper`` and ``--checkpoints`` it asks whether another
decoder (a candidate folder's) is fitted as well by the quick schedule as by the paper's slow one,
i.e. whether a character's code is found in the basin the decoder has for it.

Round 5 asks whether a second fit from the zero code (``FROM_ZERO_NAME``: 150 Adam steps at the paper's
lr 5e-3, no race, today's polish) rescues the characters that today's schedule leaves in a wrong
basin: its rows are that fit alone and ``"lower loss of the two"``, per character the fit whose final
occupancy loss is lower (the loss is the only thing a new character offers to choose by; its seconds
are both fits'). Written after session 19 found the game-like candidate decoder's quick fits of
three stylized validation characters ending in wrong basins that the paper's slow fit avoids.

Round 6 races more starts: the ``race_candidates`` best training codes (by their loss on the
candidate samples) beside the zero code and the mean, instead of the best one alone
(``RACE_MORE``), and the same with half the race batch (the race's cost then about today's). Written
after a hand run on the game-like candidate decoder: of 35023's eight best candidates, the one that
ends in its right basin (final loss 0.20, parts 95%) was the fifth by candidate loss, and the loss
after today's 30 race steps already put it first among ten starts (on 35009 too). Its rule, fixed
before its runs: a round-6 schedule becomes the default when it is as good as today's under the
shipped decoder (the margins above) and, under the game-like candidate decoder
(``--checkpoints checkpoints/experiments/game_finetune7k``), its PMD interval against today's is
below zero; of two such, the faster.

``--paper`` adds the paper's schedule (2,000 Adam steps of 2,000 points, one start) as a reference.
Result: ``benchmarks/results/shape_fit.json`` (rounds 1 and 3: ``shape_fit_round1.json``,
``shape_fit_round3.json``; ``--category quadruped``: the same names ending ``_quadruped``, on
stylized validation hippos with the shipped animal models).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from benchmarks._record import record  # noqa: E402

MARGINS = {"part_accuracy": -1.0, "iou": -0.005, "pmd_share": 0.01}


def _before():
    from zpt_lib.shape import FitSchedule

    return FitSchedule(steps=40, race_steps=40, race_batch=2000, lbfgs_steps=50, candidate_points=512, polish_points=0,
                       polish_below=0.0, race_candidates=1)


#: The schedule rounds 1 and 2 were measured against (the default before them).
BEFORE = _before()
#: Round 2's choice, the reference of round 3.
ROUND_2 = replace(BEFORE, steps=30, race_steps=30, race_batch=1000, lbfgs_steps=40, candidate_points=128)
#: The default of rounds 4 and 5 (round 3's choice), the reference of round 6.
ROUND_5 = replace(ROUND_2, polish_below=1e-4)
#: Round 5's second opinion: a fit from the zero code alone, slower steps, no race.
FROM_ZERO_NAME = "from zero, 150 steps at 5e-3"
BEST_OF_TWO = "lower loss of the two"
#: Round 6's schedules: the 8 best candidates race (10 starts), with today's race batch and with half of it.
RACE_MORE = {"race the 8 best candidates": {"race_candidates": 8},
             "race the 8 best, batch 500": {"race_candidates": 8, "race_batch": 500}}
PAPER_NAME = "paper, 2000 steps"  # a reference, never chosen


def _from_zero():
    from zpt_lib.shape import FitSchedule

    return replace(FitSchedule(), steps=150, race_steps=0, batch=2000, lr=5e-3)


def candidate_schedules(round_: int = 2) -> dict:
    """The schedules compared: the current one and cheaper ones. Round 1 changed one thing at a
    time (fewer race steps, a shorter polish, fewer samples to compare the candidate starts on, a
    smaller race batch): each alone was as good (``shape_fit_round1.json``). Round 2 stacks them,
    cheapest first, to find how far they go together. Round 3 polishes on only the samples the
    code explains worst (``FitSchedule.polish_points``) or not yet well (``polish_below``), against
    round 2's choice; the script's pick is not the default until it is measured on animals too."""
    if round_ == 6:
        return {"current": ROUND_5} | {name: replace(ROUND_5, **change) for name, change in RACE_MORE.items()}
    if round_ in (4, 5):
        from zpt_lib.shape import FitSchedule

        return {"current": FitSchedule()} | ({FROM_ZERO_NAME: _from_zero()} if round_ == 5 else {})
    if round_ == 3:
        hardest = {f"polish on the {n:,} hardest": replace(ROUND_2, polish_points=n) for n in (5000, 3000)}
        unexplained = {f"polish without the samples below {b:g}": replace(ROUND_2, polish_below=b) for b in (1e-4, 1e-3)}
        return {"current": ROUND_2, **hardest, **unexplained}
    now = BEFORE
    if round_ == 1:
        return {"current": now,
                "candidates on 256": replace(now, candidate_points=256),
                "candidates on 128": replace(now, candidate_points=128),
                "race 30": replace(now, steps=30, race_steps=30),
                "race batch 1000": replace(now, race_batch=1000),
                "polish 40": replace(now, lbfgs_steps=40),
                "race 30, candidates on 256": replace(now, steps=30, race_steps=30, candidate_points=256),
                "polish 40, candidates on 256": replace(now, lbfgs_steps=40, candidate_points=256)}
    small_race = replace(now, race_batch=1000)
    return {"current": now,
            "race batch 1000": small_race,
            "race batch 1000, candidates on 128": replace(small_race, candidate_points=128),
            "+ race 30": replace(small_race, candidate_points=128, steps=30, race_steps=30),
            "+ race 30, polish 40": replace(small_race, candidate_points=128, steps=30, race_steps=30, lbfgs_steps=40)}


def validation_poses(models, frames: int = 4, category: str = "human"):
    """Joint rotations (frames, J, 3, 3) and codes of validation clip frames, of every third motion
    (humans: walk, wave, kick, dance; animals: walk, sit, head turn)."""
    from data_gen import poses, quadruped_poses
    from zpt_lib.prior import encode

    generator = poses if category == "human" else quadruped_poses
    seed = poses.clip_seeds("validation", 1)[0]
    rotations = np.stack([poses.euler_to_rotmat(generator.make_clip(motion, seed).euler[20]).float().numpy()
                          for motion in list(generator.MOTIONS)[::3][:frames]])
    return rotations, encode(models.prior, rotations)


def validation_characters(count: int, category: str = "human") -> list:
    """Validation characters: stylized humans, (``category="quadruped"``) stylized hippos,
    (``"hippo"``) plain hippo bodies of the animals' validation pool, (``"clothed"``) clothed
    humans of the clothed validation pool, (``"game"``) game-like characters or (``"suited"``)
    astronaut-like suited ones (``data_gen.game.sample_suited_recipe``)."""
    if category == "game":
        from data_gen import game

        return [game.make_game(game.sample_game_recipe(s, "validation")) for s in game.pool_seeds("validation", count)]
    if category == "suited":
        from data_gen import game

        return [game.make_game(game.sample_suited_recipe(s, "validation"))
                for s in game.suited_pool_seeds("validation", count)]
    if category == "human":
        from data_gen import stylized

        return [stylized.make_stylized(stylized.sample_recipe(s, "validation"))
                for s in stylized.pool_seeds("validation", count)]
    if category == "clothed":
        from data_gen import clothed

        return [clothed.make_clothed(clothed.sample_clothed_recipe(s), f"clothed_validation_{s}")
                for s in clothed.clothed_pool_seeds("validation", count)]
    if category == "hippo":
        from data_gen import quadrupeds

        return [quadrupeds.make_quadruped(quadrupeds.sample_quadruped_params(s, "validation"), f"hippo_validation_{s}")
                for s in quadrupeds.quadruped_pool_seeds("validation", count)]
    from data_gen import stylized_quadrupeds as SQ

    return [SQ.make_stylized_quadruped(SQ.sample_quadruped_recipe(s, "validation"))
            for s in SQ.quadruped_recipe_seeds("validation", count)]


def measure(character, schedule, models, rotations, codes, from_zero: bool = False) -> dict:
    from zpt_lib.evaluate import without_rig
    from zpt_lib.geometry import sample_occupancy
    from zpt_lib.metrics import part_accuracy, pmd
    from zpt_lib.shape import fit_character, occupancy_iou
    from zpt_lib.skeleton import pose_character
    from zpt_lib.ttt import deform_with, make_subject

    bare = without_rig(character)
    start = time.perf_counter()
    fit = fit_character(models.shape, bare, schedule, init=None if from_zero else models.shape_codes, cache=False)
    seconds = time.perf_counter() - start
    held_out = sample_occupancy(character.vertices, character.faces, 20_000, np.random.default_rng(1))
    subject = make_subject(models.field, character.vertices, character.faces, fit.code, parts=fit.parts)
    posed = deform_with(models.field, subject, codes)
    return {"seconds": seconds, "part_accuracy": part_accuracy(fit.parts, character.parts),
            "iou": occupancy_iou(models.shape, fit.code, *held_out),
            "pmd": pmd(posed, pose_character(character, rotations)), "final_loss": fit.final_loss}


def lower_loss_of_two(first: list, second: list) -> list:
    """Per character the row of the fit whose final occupancy loss is lower; seconds: both fits'."""
    return [{**min(a, b, key=lambda r: r["final_loss"]), "seconds": a["seconds"] + b["seconds"]}
            for a, b in zip(first, second)]


def compare(rows: dict, reference: str = "current") -> dict:
    """Per schedule: means, paired differences against ``reference`` and whether it is as good."""
    from zpt_lib.metrics import paired_difference

    ref = rows[reference]
    summary = {}
    for name, per_character in rows.items():
        mean = {k: float(np.mean([r[k] for r in per_character])) for k in per_character[0]}
        diff = {k: paired_difference([r[k] for r in per_character], [r[k] for r in ref])
                for k in ("part_accuracy", "iou", "pmd", "seconds")}
        good = (diff["part_accuracy"]["interval"][0] >= MARGINS["part_accuracy"]
                and diff["iou"]["interval"][0] >= MARGINS["iou"]
                and diff["pmd"]["interval"][1] <= MARGINS["pmd_share"] * mean["pmd"])
        summary[name] = {"mean": mean, "vs_current": diff, "as_good": bool(good)}
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--characters", type=int, default=16)
    parser.add_argument("--paper", action="store_true", help="add the paper's 2,000-step schedule")
    parser.add_argument("--round", type=int, default=2, choices=[1, 2, 3, 4, 5, 6],
                        help="1: one change at a time; 2: the changes stacked (default); 3: a polish on fewer samples; "
                             "4: today's schedule alone; 5: and a second fit from the zero code; "
                             "6: more candidates in the race")
    parser.add_argument("--checkpoints", default=None, help="the models' folder (default: the shipped ones)")
    parser.add_argument("--record", default=None, help="results/NAME.json (default: by round and category)")
    parser.add_argument("--category", default="human", choices=["human", "quadruped"],
                        help="the validation characters and shipped models: stylized humans (default) or hippos")
    args = parser.parse_args(argv)
    import torch
    from tqdm.auto import tqdm

    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS, load_models
    from zpt_lib.shape import PAPER_SCHEDULE

    models = load_models(args.checkpoints or DEFAULT_CHECKPOINTS, category=args.category)
    rotations, codes = validation_poses(models, category=args.category)
    characters = validation_characters(args.characters, args.category)
    schedules = candidate_schedules(args.round) | ({PAPER_NAME: PAPER_SCHEDULE} if args.paper else {})
    measure(characters[0], schedules["current"], models, rotations, codes)  # warm up (first-call costs)
    rows = {name: [] for name in schedules}
    for character in tqdm(characters, desc="validation characters"):
        for name, schedule in schedules.items():  # interleaved: machine noise falls on every schedule alike
            rows[name].append({"character": character.name,
                               **measure(character, schedule, models, rotations, codes, name == FROM_ZERO_NAME)})
    zero_lower = []
    if args.round == 5:
        rows[BEST_OF_TWO] = lower_loss_of_two(rows["current"], rows[FROM_ZERO_NAME])
        zero_lower = [a["character"] for a, b in zip(rows["current"], rows[FROM_ZERO_NAME])
                      if b["final_loss"] < a["final_loss"]]
        print(f"the fit from zero has the lower loss on {len(zero_lower)} of {len(characters)}: {', '.join(zero_lower)}")
    summary = compare({k: [{m: r[m] for m in ("seconds", "part_accuracy", "iou", "pmd")} for r in v]
                       for k, v in rows.items()})
    good = [k for k, s in summary.items() if s["as_good"] and k != PAPER_NAME]
    chosen = min(good, key=lambda k: summary[k]["mean"]["seconds"])
    print(f"{'schedule':30s} {'seconds':>8s} {'parts %':>8s} {'IoU':>7s} {'PMD':>7s}   vs current: parts, IoU, PMD")
    for name, s in summary.items():
        m, d = s["mean"], s["vs_current"]
        ci = lambda k: "[{:+.3f}, {:+.3f}]".format(*d[k]["interval"])  # noqa: E731
        print(f"{name:30s} {m['seconds']:8.2f} {m['part_accuracy']:8.2f} {m['iou']:7.4f} {m['pmd']:7.3f}   "
              f"{ci('part_accuracy')} {ci('iou')} {ci('pmd')}"
              + ("  <- chosen" if name == chosen else "  as good" if s["as_good"] else ""))
    name = {1: "shape_fit_round1", 2: "shape_fit", 3: "shape_fit_round3", 4: "shape_fit_round4",
            5: "shape_fit_round5", 6: "shape_fit_round6"}[args.round]
    name = args.record or name + ("" if args.category == "human" else f"_{args.category}")
    print("written", record(name, {"checkpoints": args.checkpoints or "shipped",
        "pool": "stylized validation characters (data_gen.stylized.pool_seeds('validation'))" if args.category == "human"
        else "stylized validation hippos (data_gen.stylized_quadrupeds.quadruped_recipe_seeds('validation'))",
        "round": args.round, "characters": args.characters, "torch_threads": torch.get_num_threads(), "margins": MARGINS,
        "schedules": {k: asdict(v) for k, v in schedules.items()}, "summary": summary, "chosen": chosen,
        "from_zero_lower_loss": zero_lower,
        "per_character": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
