"""Two full evaluations compared case by case: did a change of models move a method's PMD and ELS?

Pairs the per-case rows of two ``eval.json`` records (the same suites, characters and clips: the
pairs are drawn by seed) and reports, per suite, the paired per-character difference ``after -
before`` of one method with its 95% bootstrap interval (``zpt_lib.evaluate.paired``). ``--before``
is a git revision whose ``benchmarks/results/eval.json`` is the earlier record; ``--after`` a file
(default: the current record). Part accuracy (``--method``'s parts, %) is compared the same way,
per suite, over the characters both records give GT parts for. Writes
``benchmarks/results/eval_compare_NAME.json``.

    python benchmarks/eval_compare.py --before 2b4ef38 --name session21
    python benchmarks/eval_compare.py --before benchmarks/results/eval_main_session34.json \
        --after out/eval_trust/eval.json --method rig_export --name session34_trust_rig_export

Session 33's gate of ``prepare(parts="auto")`` (the parts read off the fitted skeleton for humans,
``zpt_lib.parts.parts_with_bones``; the decoder's for animals) as the default, written before the
branch's evaluation was read: the default changes when (1) the real suite's part accuracy is
measurably higher (paired interval over its characters above zero), (2) no human suite's (stylized,
clothed, game, real) part accuracy is measurably lower, and (3) on no human suite is the PMD of
``ours`` or ``rig_export`` measurably higher (interval above zero) or their ELS measurably lower
(interval below zero). ``ours_no_ttt`` (whose poses do not read the parts) is the control: a
measurable change there would mean the two records differ by more than the parts.

Session 34's gate of ``prepare(parts="auto")`` with its new meaning (the decoder's parts unless the fitted
skeleton's disagree with them on most of the mesh, then the skeleton's alone,
``zpt_lib.parts.parts_trusting_bones``, chosen on the validation pools with A-posed copies,
``carried_parts_sources_trust.json``), written before the branch's evaluation was read: the same three conditions
as session 33's, against a fresh record of main's code (the branch differs from it by the default alone, so the
control needs no allowance for another CPU or older code: ``eval_main_session34.json``, ``zpt eval --profile
full`` on a358b24), judged on the human suites (stylized, clothed, game, real; the animals' parts do not change).
Result (``eval_trust_bones.json``, ``eval_compare_session34_trust_bones_*.json``): **not the default**: (1) fails,
the real parts +6.8 [-3.3, +21.0] points; (3) fails, the rig's real PMD +0.41 [+0.00, +1.13] (one character without
GT parts, the Cyberpunk walker, 45.9 -> 49.8); (2) stylized -2.2 [-6.7, +0.0] (one character, 96.5% -> 52.0%), not
below zero over the whole interval. The control moved by 0.00 on every suite.

Session 35's gate of ``prepare(parts="auto")`` as round 5 of ``benchmarks/carried_parts.py`` left it (the agreement
read on the vertices the skeleton puts in the arms, below 0.5 the skeleton's parts alone: ``zpt_lib.parts.
BONE_TRUST_ON``, ``carried_parts_sources_arms.json``), written before the branch's evaluation was read: session 34's
three conditions, against the same record of main's code (``eval_main_session34.json``: with ``DEFAULT_PARTS =
"decoder"`` main's poses are a358b24's; the branch differs from main by the default alone), on the human suites.
Result (branch ``gate-trust-arms``, commit 9258c67 = main's 1d1d202 with ``DEFAULT_PARTS = "auto"``, local only;
``eval_trust_arms.{json,md}``, ``eval_compare_session35_trust_arms_*.json``): **not the default**. On the generated
suites the new rule did what validation said: the stylized and game-like characters the first rule wrongly switched
keep the decoder's parts (stylized +0.0, game-like +1.8 [+0.0, +4.9]: 110000 77.8 -> 89.5, 110017 58.6 -> 83.5). On the
real suite it made the same choices as session 34's, so the same two conditions fail: (1) the real parts +6.8 [-3.3,
+21.0] points; (3) the rig's real PMD +0.41 [+0.002, +1.13] (the big Cyberpunk walker, Cyberpunk_Enemy_Large, +3.9). The control
moved by 0.00 on every suite.

Session 35's gate of ``zpt_lib.pipeline.NO_HUMAN_REST = "t-pose"`` (a mesh no human body fits, the rest fit's distance
above ``zpt_lib.rest.HUMAN_FIT_CHAMFER``, chosen on validation humans and animals by ``benchmarks/human_fit.py``, has
its rest read as our T-pose and the decoder's parts), written before the branch's evaluation was read, against the
same record of main (``eval_main_session34.json``; the branch differs from main by that default alone, and main's
poses are a358b24's): the default changes when (1) on no suite is the PMD of ``ours`` or ``rig_export`` measurably
higher (paired interval above zero) or its ELS measurably lower (below zero), and (2) on the real suite the mean
paired PMD difference of ``ours`` is below zero. Every character the check does not flag must move by exactly 0.00
(the control: what it flags is all that differs).
Result (branch ``gate-no-human``, commit 8350bb8 = main's 1f5b29d with the default; ``eval_compare_session35_no_human_*``):
**the default**: it flagged two real robots and no generated character (the big Cyberpunk walker, ours 43.4 -> 28.6,
the rig 45.9 -> 28.8; the frog mech 9.92 -> 9.82), the real suite's paired difference -1.36 [-4.05, +0.00] for ours
and -1.56 [-4.67, +0.00] for the rig, no interval on the wrong side; every other character within 0.00001. Its
record is ``eval.json``.

Session 35's second gate of ``prepare(parts="auto")`` (the arms rule), now on top of that default, written before
the branch's evaluation was read: session 34's three conditions, against ``eval.json`` (8350bb8; the branch
``gate-arms-no-human`` differs from it by ``DEFAULT_PARTS = "auto"`` alone), on the human suites.
Result (cac56ff, ``eval_arms_no_human.{json,md}``, ``eval_compare_session35_arms_no_human_*.json``): **not the default**,
and now for one reason only: (1) the real parts +7.4 [-2.8, +21.2] points over 7, not measurable. (3) passes now, the
walker keeping the decoder's parts (the rig's real PMD +0.00 [-0.01, +0.03], ours -0.00 [-0.02, +0.01]; the rig's
game-like +0.04 [+0.00, +0.09], not above zero); (2) passes (game-like parts +1.8 [+0.0, +4.9], stylized and
clothed +0.0). The control moved by 0.00.

Session 38's reading of the rested models on the real suite (``zpt eval --profile full --suites real --route``: a
character whose estimated rest turns a limb is read by ``checkpoints/rested/``, the rest training route of #18 item 2,
which asks for both routes measured on the real set), written before the run was read: it does not choose the default,
which validation already decided (``rest_training_routed.json``: the A-posed PMD measurably lower, but the ELS clause
missed). Reported as it comes, against ``eval.json`` (8350bb8; main's code since differs from it by nothing a
non-routed case runs): per method (``ours``, ``ours_no_ttt``, ``rig_export``) the real suite's paired PMD and ELS
differences, and the part accuracy's; every character the estimate does not route must move by 0.00 (the control).
Result (``eval_route_real.{json,md}``, ``eval_compare_session38_route_real_*.json``): 6 of 11 routed, the other five
moved by 0.00; ours -0.36 [-2.24, +1.73], no measurable difference, ELS -0.014 [-0.026, -0.003], measurably lower;
the rig -0.46 [-2.23, +1.29], ELS -0.039 [-0.079, -0.011]; ``ours_no_ttt`` -0.33 [-1.97, +1.15]; parts +11.5 [-2.3,
+25.8] points over 7 (30.6% -> 42.2%). Five routed characters lower (the Bee astronaut 17.63 -> 10.72), the red panda
astronaut higher (9.39 -> 17.43).

Session 40's reading of ``checkpoints/experiments/suited`` on the real suite (after its choice on the validation
pools, ``game_training_suited.json``; ``zpt eval --profile full --suites real --checkpoints
checkpoints/experiments/suited --out out/eval_suited_real``, against ``eval.json``), written before the run: a report,
not the gate to a default (the other suites are not re-run in this session). Read: ours' paired PMD difference over
the real humanoids below zero over its whole interval = the suited copies help real characters; above zero = they
cost; otherwise no measurable difference. ELS, the rig's PMD and the parts are read the same way, and per character
for the five that share the astronauts' rig (the four astronauts and the Space enemy).
Result (``eval_suited_real.json``, ``eval_compare_session40_suited_real_*.json``): ours -0.14 [-1.20, +0.80], no
measurable difference; ELS -0.018 [-0.045, +0.006]; the rig -0.01 [-1.27, +1.08] with ELS -0.029 [-0.059, -0.002]
(lower); parts +12.2 [+7.8, +16.0] points (higher). Bee astronaut 17.63 -> 13.10, flamingo 11.56 -> 9.46, frog
24.68 -> 26.92, red panda 9.39 -> 9.40, Space enemy 11.52 -> 12.10; the Knight 11.46 -> 13.05.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from _record import RESULTS, record

SUITES = ("stylized", "clothed", "game", "real", "hippo", "stylized-hippo", "real-quadruped")


def recorded_at(revision: str) -> dict:
    """The eval.json record of a git revision."""
    text = subprocess.run(["git", "show", f"{revision}:benchmarks/results/eval.json"], check=True,
                          capture_output=True, text=True, cwd=RESULTS).stdout
    return json.loads(text)


def case_key(row: dict) -> tuple:
    return row["character"], row.get("clip")


def compare(before: dict, after: dict, method: str) -> dict:
    """{suite: {pmd: paired, els: paired, cases}} of ``method``, after - before, over the cases both hold."""
    from zpt_lib.evaluate import paired

    out = {}
    for suite in SUITES:
        earlier = {case_key(r): r for r in before["metrics"]["per_character"].get(suite, [])}
        rows = [{"character": r["character"], "pairs": r["pairs"], "after": r[method], "before": earlier[case_key(r)][method]}
                for r in after["metrics"]["per_character"].get(suite, []) if case_key(r) in earlier]
        if rows:
            out[suite] = {"cases": len(rows), **{k: paired(rows, "after", "before", k) for k in ("pmd", "els")}}
    return out


def compare_parts(before: dict, after: dict, method: str) -> dict:
    """{suite: paired} of ``method``'s part accuracy (%), after - before, per character both hold."""
    from zpt_lib.evaluate import paired

    earlier = {(r["suite"], r["character"]): r for r in before["metrics"]["per_character"].get("parts", [])}
    out = {}
    for suite in SUITES:
        rows = [{"character": r["character"], "pairs": 1, "after": {"parts": r[method]},
                 "before": {"parts": earlier[(suite, r["character"])][method]}}
                for r in after["metrics"]["per_character"].get("parts", [])
                if r["suite"] == suite and method in r and method in earlier.get((suite, r["character"]), {})]
        if rows:
            out[suite] = paired(rows, "after", "before", "parts")
    return out


def _shown(path: str) -> str:
    """A path as the record names it: relative to the repository when inside it (no machine's folders)."""
    from pathlib import Path

    try:
        return str(Path(path).resolve().relative_to(RESULTS.parent.parent))
    except ValueError:
        return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True,
                        help="git revision of the earlier eval.json, or a file (a record kept beside it)")
    parser.add_argument("--after", default=str(RESULTS / "eval.json"), help="the later eval.json (a file)")
    parser.add_argument("--method", default="ours")
    parser.add_argument("--name", required=True, help="results/eval_compare_NAME.json")
    args = parser.parse_args()
    before_is_file = os.path.isfile(args.before)
    before = json.loads(open(args.before).read()) if before_is_file else recorded_at(args.before)
    after = json.loads(open(args.after).read())
    table = compare(before, after, args.method)
    for suite, row in table.items():
        p, e = row["pmd"], row["els"]
        print(f"{suite:15s} {args.method} PMD {p['mean']:+.2f} [{p['interval'][0]:+.2f}, {p['interval'][1]:+.2f}] "
              f"(lower on {p['lower_share']:.0%} of {p['characters']}), ELS {e['mean']:+.3f} "
              f"[{e['interval'][0]:+.3f}, {e['interval'][1]:+.3f}]")
    parts = compare_parts(before, after, args.method)
    for suite, p in parts.items():
        print(f"{suite:15s} {args.method} part accuracy {p['mean']:+.1f} [{p['interval'][0]:+.1f}, "
              f"{p['interval'][1]:+.1f}] points over {p['characters']} characters")
    path = record(f"eval_compare_{args.name}", {
        "method": args.method, "before": {"file" if before_is_file else "revision": _shown(args.before),
                                          "commit": before["commit"]},
        "after": {"file": _shown(args.after), "commit": after["commit"]}, "after_minus_before": table,
        "part_accuracy_after_minus_before": parts})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
