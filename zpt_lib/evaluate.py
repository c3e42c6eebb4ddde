"""The evaluation behind ``zpt eval`` (paper section 4, Tables 1, 2 and 4; design section 5).

Every method runs on the same (character, pose) pairs, and every number is measured in the GT rest
mesh's normalised frame (height 1, bounding box centred):

* ``stylized`` (the paper's Mixamo role): unseen generated stylized test characters x frames of
  held-out motion clips; GT = the character's own rig posed by the frame's rotations.
* ``clothed`` (the MGN role): the clothed test pool, the same way.
* ``ablation`` (Table 4's role): the stylized pairs again, with the full method beside each of its
  parts removed. The paper ran it on MGN; we run it on the stylized characters, where the inverse
  constraint is meant to matter (their parts are learnt without labels) and TTT has most to fix.
* ``parts`` (Table 2's role): the share of vertices whose predicted part is the GT part, on the
  characters of the suites above and on every rigged realdata humanoid.
* ``real``: each rigged realdata glTF with animation clips (Knight, CesiumMan). GT = the file's own
  skinning at a clip frame, with the root's travel and heading taken out (our poses are root-relative
  and face forward, as every pose code is); the pose = a code fitted to that frame's joint positions
  (the paper's Mixamo protocol); our transfer starts from the rest mesh with the rig removed.
* ``hippo`` (Table 3's role, quadruped models): the held-out hippo bodies (heavier and shorter-legged
  than every training animal) x frames of held-out quadruped clips; GT = their own rig.
  ``stylized-hippo``: the stylized hippo test pool (cartoon proportions, antlers, hats...) the same way.
* ``real-quadruped``: the realdata animals. Husky <-> Wolf cross-character: GT = the target animal
  posed by its own rig with the source animal's joint rotations copied by name (they share a
  skeleton), the pose = the source's clip frame retargeted to our skeleton; the Fox with its own clips.

Methods: ``do_nothing`` (the rest mesh: a high ELS with a large PMD, printed beside every table),
``ours`` (shape code fitted, M, test-time training), ``ours_no_ttt``, ``ours_no_inverse`` (shape
module trained without the inverse constraint, and a pose field trained on its features),
``ours_no_volume`` / ``ours_no_edge`` / ``ours_no_driving`` (that TTT term off), and
``skinning_transfer`` (:mod:`zpt_lib.baselines`), and ``rig_export``: the rig ``zpt rig`` hands over
(:mod:`zpt_lib.rig_export`: M's joints, its weights tuned by TTT over the pair's poses, 4 per vertex,
rigid pieces) posed by the pose's decoded rotations with plain linear blend skinning, as a game
engine plays it. Every method gets the same pose code.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from zpt_lib.config import REALDATA, REPO_ROOT

REAL_HUMANOIDS = ["quaternius/KnightCharacter.glb", "quaternius/Adventurer_male.glb",
                  "quaternius/Witch_female.glb", "khronos/CesiumMan.glb"]
NO_INVERSE = {"folder": REPO_ROOT / "checkpoints" / "no_inverse",
              "shape": REPO_ROOT / "checkpoints" / "shape_human_no_inverse.pt"}

#: realdata animal -> the animal whose clips pose it (None: its own clips)
REAL_QUADRUPEDS = {"quaternius/Husky.glb": "quaternius/Wolf.glb", "quaternius/Wolf.glb": "quaternius/Husky.glb",
                   "khronos/Fox.glb": None}

TTT_CHANGES = {"ours": {}, "ours_no_volume": {"w_volume": 0.0}, "ours_no_edge": {"w_edge": 0.0},
               "ours_no_driving": {"w_driving": 0.0}, "ours_no_inverse": {}}
MAIN_METHODS = ("do_nothing", "ours", "ours_no_ttt", "skinning_transfer", "rig_export")
SUITE_METHODS = {
    "stylized": MAIN_METHODS,
    "clothed": MAIN_METHODS,
    "ablation": ("ours", "ours_no_ttt", "ours_no_inverse", "ours_no_volume", "ours_no_edge", "ours_no_driving"),
    "real": MAIN_METHODS,
    "hippo": MAIN_METHODS,
    "stylized-hippo": MAIN_METHODS,
    "real-quadruped": MAIN_METHODS,
}
#: the suites run with the quadruped models
QUADRUPED_SUITES = ("hippo", "stylized-hippo", "real-quadruped")

#: The paper's figures (Tables 1-4): PMD x100, ELS, part accuracy in %.
PAPER = {
    "stylized": {"ours": {"pmd": 5.06, "els": 0.88}, "SPT": {"pmd": 5.29, "els": 0.59},
                 "NBS": {"pmd": 7.04, "els": 0.66}},
    "clothed": {"ours": {"pmd": 0.99, "els": 0.89}, "SPT": {"pmd": 1.82, "els": 0.85},
                "NBS": {"pmd": 1.33, "els": 0.70}},
    "ablation (MGN)": {"ours": {"pmd": 0.99, "els": 0.89}, "ours_no_inverse": {"pmd": 1.26, "els": 0.88},
                       "ours_no_volume": {"pmd": 1.02, "els": 0.88}},
    "parts": {"ours": 86.9, "SPT": 75.6, "NBS": 67.8},
    "hippo": {"ours": {"pmd": 8.28, "els": 0.86}, "SPT": {"pmd": 10.28, "els": 0.28}},
}


@dataclass
class EvalProfile:
    stylized: int  # characters
    clothed: int
    poses: int  # held-out clip frames per character
    real_clips: int | None  # clips per real character (None: all)
    real_frames: int  # frames per clip
    hippo: int = 0  # hippo test bodies
    stylized_hippo: int = 0  # stylized hippo test characters


PROFILES = {"quick": EvalProfile(stylized=2, clothed=1, poses=2, real_clips=1, real_frames=2, hippo=1, stylized_hippo=1),
            "full": EvalProfile(stylized=20, clothed=10, poses=8, real_clips=None, real_frames=4, hippo=10,
                                stylized_hippo=10)}


@dataclass
class Context:
    """What every pair is evaluated with: the shipped models, the no-inverse models (or None when
    they are not there) and the skinning-transfer baseline built on the shipped driving body."""

    models: object
    no_inverse: object
    baseline: object

    @classmethod
    def load(cls, folder=None, category: str = "human") -> "Context":
        from zpt_lib.baselines import SkinningTransfer
        from zpt_lib.pipeline import DEFAULT_CHECKPOINTS, load_models

        models = load_models(folder or DEFAULT_CHECKPOINTS, category=category)
        no_inverse = None
        if category == "human" and (NO_INVERSE["folder"] / "pose_human.pt").is_file() and NO_INVERSE["shape"].is_file():
            no_inverse = load_models(NO_INVERSE["folder"], shape=NO_INVERSE["shape"])
        return cls(models, no_inverse, SkinningTransfer.from_subject(models.driving_body))


def prepare_for(ctx: Context, character) -> dict:
    """The character prepared (shape code, parts, M's features) by each set of models there is:
    ``ours`` and, when its models are there, ``ours_no_inverse``. Done once per character."""
    from zpt_lib.pipeline import prepare

    runs = {"ours": ctx.models, "ours_no_inverse": ctx.no_inverse}
    return {name: prepare(character, models) for name, models in runs.items() if models is not None}


def posed_by_methods(ctx: Context, character, codes, methods, prepared: dict | None = None) -> dict:
    """Every method's posed vertices (B, N, 3) of ``character`` (its rest mesh; no rig is read)
    for the pose codes (B, latent). ``prepared``: :func:`prepare_for`'s result, when already made.
    ``ours_no_inverse`` is left out when its models are missing."""
    import torch

    from zpt_lib.ttt import TTTConfig, deform_with, fine_tune

    prepared = prepare_for(ctx, character) if prepared is None else prepared
    codes = np.asarray(codes, np.float32)
    posed = {}
    for name in methods:
        if name == "do_nothing":
            posed[name] = np.broadcast_to(character.vertices, (len(codes), *character.vertices.shape))
        elif name in ("skinning_transfer", "rig_export"):
            with torch.no_grad():
                rotations = ctx.models.prior.decode(torch.as_tensor(codes)).numpy()
            if name == "skinning_transfer":
                posed[name] = ctx.baseline.pose(character.vertices, rotations)
            else:
                from zpt_lib.rig_export import character_rig
                from zpt_lib.ttt import tuning_poses

                ours = prepared["ours"]
                posed[name] = character_rig(ctx.models, ours.subject, ours.parts, tuning_poses(codes)).pose(rotations)
        else:
            key = "ours_no_inverse" if name == "ours_no_inverse" else "ours"
            if key not in prepared:
                continue
            models = ctx.no_inverse if key == "ours_no_inverse" else ctx.models
            subject = prepared[key].subject
            params = None
            if name != "ours_no_ttt":
                cfg = replace(TTTConfig(), **TTT_CHANGES[name])
                params, _ = fine_tune(models.field, subject, models.driving_body, codes, cfg)
            posed[name] = deform_with(models.field, subject, codes, params)
    return posed


def predicted_parts(ctx: Context, character, prepared: dict | None = None) -> dict:
    """The part per vertex predicted by each shape module there is (``ours``, ``ours_no_inverse``)."""
    prepared = prepare_for(ctx, character) if prepared is None else prepared
    return {name: p.parts for name, p in prepared.items()}


def score(posed: dict, truth, faces) -> dict:
    """PMD and ELS per method, over the pairs of one character."""
    from zpt_lib.metrics import els, pmd

    return {name: {"pmd": pmd(p, truth), "els": els(p, truth, faces)} for name, p in posed.items()}


# ---------------------------------------------------------------------------------------------
# The suites' characters and poses
# ---------------------------------------------------------------------------------------------

def evaluation_characters(kind: str, count: int) -> list:
    """The first ``count`` characters of a test pool (never seen in training): ``stylized``,
    ``clothed``, ``hippo`` (the hippo test bodies) or ``stylized-hippo``."""
    from data_gen import clothed, quadrupeds, stylized, stylized_quadrupeds

    if kind == "stylized":
        return [stylized.make_stylized(stylized.sample_recipe(s, "test")) for s in stylized.pool_seeds("test", count)]
    if kind == "hippo":
        return [quadrupeds.make_quadruped(quadrupeds.sample_quadruped_params(s, "test"), f"hippo_{s}")
                for s in quadrupeds.quadruped_pool_seeds("test", count)]
    if kind == "stylized-hippo":
        return [stylized_quadrupeds.make_stylized_quadruped(stylized_quadrupeds.sample_quadruped_recipe(s, "test"))
                for s in stylized_quadrupeds.quadruped_recipe_seeds("test", count)]
    return [clothed.make_clothed(clothed.sample_clothed_recipe(clothed.CLOTHED_SEED + i)) for i in range(count)]


def evaluation_poses(count: int, salt: int, category: str = "human") -> np.ndarray:
    """``count`` frames (count, J, 3, 3) of the held-out motion clips of ``category`` (one test
    clip per motion), drawn for one character (``salt``): different characters see different frames."""
    from data_gen.poses import euler_to_rotmat
    from zpt_lib.train import held_out_clip_poses

    frames = held_out_clip_poses(1, category)
    pick = np.random.default_rng([salt, 7]).choice(len(frames), count, replace=False)
    return euler_to_rotmat(frames[np.sort(pick)]).float().numpy()


def real_characters(names=REAL_HUMANOIDS, category: str = "human") -> list:
    """The rigged realdata characters there are (humanoids, or ``category="quadruped"`` animals),
    with GT parts from their skin weights."""
    from zpt_lib import parts as P
    from zpt_lib.io import load_character

    table, part_names = ((P.QUADRUPED_RIG_BONE_TO_PART, P.QUADRUPED_PART_NAMES) if category == "quadruped"
                         else (P.OTHER_RIG_BONE_TO_PART, P.PART_NAMES))
    out = []
    for name in names:
        if (REALDATA / name).is_file():
            c = load_character(REALDATA / name, category=category)
            bone_to_part = P.rig_bone_to_part(c.joint_names, c.joint_parents, table)
            c.parts = P.parts_from_weights(c.skin_weights, c.joint_names, bone_to_part, part_names)
            out.append(c)
    return out


def _yaw(left: np.ndarray) -> float:
    """The heading (about +y) of a left-right hip vector."""
    return float(np.arctan2(left[2], left[0]))


def _turn_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float64)


def real_frames(character, clip: str, times, prior, source=None):
    """For a rigged glTF character: the GT posed vertices (T, N, 3) at ``times`` of ``clip``, in
    its normalised frame, root travel and heading removed; and the pose codes (T, latent).

    ``source``: another rig (a :class:`zpt_lib.io.GltfRig` with the same joint names) whose clip
    poses the character, its joint rotations copied by name (a cross-character pair); the codes
    then come from the source's motion. Humans: codes fitted to the frames' joint positions (the
    paper's Mixamo protocol). Animals: codes from the retargeted rotations and bone directions
    (:func:`zpt_lib.retarget.code_from_motion`), because the Quaternius animals' front legs end
    without a foot joint, so their joint positions leave the lower leg's direction open."""
    from zpt_lib.retarget import (
        HUMAN_SKELETON,
        code_from_joint_positions,
        code_from_motion,
        match_joints,
        motion_from_gltf,
        skeleton_for,
    )

    rig, transform = character.meta["rig"], character.transform
    skeleton = skeleton_for(prior.config.joint_names)
    _, mapping = match_joints(rig.joint_names, str(character.meta.get("file", character.name)), skeleton)
    hips = mapping[skeleton.axis_pair[0]]
    left, right = (mapping[j] for j in skeleton.left_pair)
    rest = transform.to_normalised(rig.rest_joint_positions())
    truths, joints = [], [rig.rest_joint_positions()]
    for t in times:
        verts = transform.to_normalised(rig.posed_vertices(clip, t, source)).astype(np.float64)
        j_file = rig.joint_positions(clip, t, source)
        j = transform.to_normalised(j_file)
        # turn about +y so that the hips face as in the rest pose, then put them back at rest
        turn = _turn_y(_yaw(j[left] - j[right]) - _yaw(rest[left] - rest[right]))
        truths.append((verts - j[hips]) @ turn.T + rest[hips])
        joints.append(j_file)
    if skeleton is HUMAN_SKELETON:
        # the rest skeleton first: the code fit reads the file's axes from the first frame
        codes = code_from_joint_positions(prior, np.stack(joints), rig.joint_names)[1:]
    else:
        codes = code_from_motion(prior, motion_from_gltf(source or rig, clip, np.asarray(times)))[0]
    return np.stack(truths).astype(np.float32), codes


def without_rig(character):
    """The same mesh as a new, unrigged character (what the method is given)."""
    from zpt_lib.character import Character

    return Character(character.vertices, character.faces, name=character.name, transform=character.transform)


# ---------------------------------------------------------------------------------------------
# Running the suites
# ---------------------------------------------------------------------------------------------

def _part_accuracy(parts: dict, truth) -> dict:
    from zpt_lib.metrics import part_accuracy

    return {name: part_accuracy(p, truth) for name, p in parts.items()}


def quadruped_context(folder=None):
    """The quadruped models' :class:`Context`, or None when their checkpoints are not there."""
    from zpt_lib.pipeline import DEFAULT_CHECKPOINTS

    folder = Path(folder or DEFAULT_CHECKPOINTS)
    needed = ("shape_quadruped.pt", "pose_quadruped.pt", "driving_body_quadruped.npz")
    return Context.load(folder, "quadruped") if all((folder / n).is_file() for n in needed) else None


def _real_cases(prof: EvalProfile, ctx: Context, quad: Context | None) -> list:
    """(suite, character, context, clips, source rig or None) of every realdata character there is."""
    cases = [("real", c, ctx, list(c.meta.get("clips", []))[:prof.real_clips], None) for c in real_characters()]
    if quad is not None:
        animals = {name: real_characters([name], "quadruped") for name in REAL_QUADRUPEDS}  # each file read once
        for name, source_name in REAL_QUADRUPEDS.items():
            found, source = animals[name], animals[source_name] if source_name else animals[name]
            if found and source:
                rig = source[0].meta["rig"] if source_name else None
                cases.append(("real-quadruped", found[0], quad, list(source[0].meta.get("clips", []))[:prof.real_clips], rig))
    return cases


def evaluate(profile_name: str = "quick", folder=None, progress: bool = True) -> dict:
    """Run every suite of the profile; returns the report's metrics (see :func:`write_report`).
    The quadruped suites run when the quadruped checkpoints are in ``folder``."""
    from tqdm.auto import tqdm

    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    prof = PROFILES[profile_name]
    ctx, quad = Context.load(folder), quadruped_context(folder)
    rows = {suite: [] for suite in (*SUITE_METHODS, "parts")}
    generated = [("stylized", c, ctx) for c in evaluation_characters("stylized", prof.stylized)] + \
                [("clothed", c, ctx) for c in evaluation_characters("clothed", prof.clothed)]
    if quad is not None:
        generated += [("hippo", c, quad) for c in evaluation_characters("hippo", prof.hippo)] + \
                     [("stylized-hippo", c, quad) for c in evaluation_characters("stylized-hippo", prof.stylized_hippo)]
    real = _real_cases(prof, ctx, quad)
    total = len(generated) + sum(1 + len(clips) for _, _, _, clips, _ in real)
    with tqdm(total=total, desc="evaluating", unit="case", disable=not progress) as bar:
        for i, (suite, character, c) in enumerate(generated):
            rotations = evaluation_poses(prof.poses, salt=i, category=c.models.category)
            codes = encode(c.models.prior, rotations)
            bare = without_rig(character)
            prepared = prepare_for(c, bare)
            suites = (suite, "ablation") if suite == "stylized" else (suite,)
            methods = tuple(dict.fromkeys(m for s in suites for m in SUITE_METHODS[s]))
            scores = score(posed_by_methods(c, bare, codes, methods, prepared),
                           pose_character(character, rotations), character.faces)
            for s in suites:
                rows[s].append({"character": character.name, "pairs": len(codes),
                                **{m: scores[m] for m in SUITE_METHODS[s] if m in scores}})
            rows["parts"].append({"suite": suite, "character": character.name,
                                  **_part_accuracy(predicted_parts(c, bare, prepared), character.parts)})
            bar.update()
        for suite, character, c, clips, source in real:
            bare = without_rig(character)
            prepared = prepare_for(c, bare)
            for clip in clips:
                duration = (source or character.meta["rig"]).clip_duration(clip)
                times = np.linspace(0, duration, prof.real_frames + 2)[1:-1]  # inside the clip
                truth, codes = real_frames(character, clip, times, c.models.prior, source)
                posed = posed_by_methods(c, bare, codes, SUITE_METHODS[suite], prepared)
                name = character.name + (f" <- {Path(source.path).stem}" if source is not None else "")
                rows[suite].append({"character": name, "clip": clip, "pairs": len(codes),
                                    **score(posed, truth, character.faces)})
                bar.update()
            rows["parts"].append({"suite": suite, "character": character.name,
                                  **_part_accuracy(predicted_parts(c, bare, prepared), character.parts)})
            bar.update()
    return summarise(rows, profile_name, ctx)


def summarise(rows: dict, profile_name: str, ctx: Context) -> dict:
    """Per suite and method: PMD, ELS and pairs (pair-weighted means over the rows); part accuracy
    per suite; the goals of the evaluation issue, met or missed and by how much."""
    metrics = {"profile": profile_name, "suites": {}, "per_character": rows, "paper": PAPER,
               "no_inverse_models": ctx.no_inverse is not None}
    for suite in SUITE_METHODS:
        table = {}
        for method in SUITE_METHODS[suite]:
            hits = [r for r in rows[suite] if method in r]
            if not hits:
                continue
            pairs = np.array([r["pairs"] for r in hits], float)
            table[method] = {k: float(np.average([r[method][k] for r in hits], weights=pairs)) for k in ("pmd", "els")}
            table[method]["pairs"] = int(pairs.sum())
        metrics["suites"][suite] = table
    parts = {}
    for suite in ("stylized", "clothed", "real", *QUADRUPED_SUITES):
        hits = [r for r in rows["parts"] if r["suite"] == suite]
        parts[suite] = {m: float(np.mean([r[m] for r in hits])) for m in ("ours", "ours_no_inverse")
                        if hits and all(m in r for r in hits)}
        if not parts[suite]:
            del parts[suite]
    metrics["suites"]["parts"] = parts
    metrics["goals"] = goals(metrics["suites"])
    return metrics


def goals(suites: dict) -> list:
    """The issue's goals against the paper's figures, each with our value and the margin."""
    out = []

    def goal(what, value, target, higher):
        if value is None:
            return
        met = value >= target if higher else value <= target
        out.append({"goal": what, "target": target, "value": value, "met": bool(met),
                    "short_by": 0.0 if met else abs(value - target)})

    def get(suite, method, key):
        return suites.get(suite, {}).get(method, {}).get(key)

    goal("stylized PMD <= 5.06", get("stylized", "ours", "pmd"), 5.06, False)
    goal("stylized ELS >= 0.88", get("stylized", "ours", "els"), 0.88, True)
    goal("clothed PMD <= 0.99", get("clothed", "ours", "pmd"), 0.99, False)
    goal("clothed ELS >= 0.89", get("clothed", "ours", "els"), 0.89, True)
    goal("stylized part accuracy >= 86.9%", suites.get("parts", {}).get("stylized", {}).get("ours"), 86.9, True)
    goal("hippo PMD <= 8.28", get("hippo", "ours", "pmd"), 8.28, False)
    goal("hippo ELS >= 0.86", get("hippo", "ours", "els"), 0.86, True)
    for suite in ("stylized", "hippo"):
        for key in ("pmd", "els"):
            ours, base = get(suite, "ours", key), get(suite, "skinning_transfer", key)
            if ours is not None and base is not None:
                goal(f"{suite} {key.upper()}: ours better than skinning transfer ({base:.3f})", ours, base, key == "els")
    for suite in ("real", "real-quadruped"):
        ours, exported = get(suite, "ours", "pmd"), get(suite, "rig_export", "pmd")
        if ours is not None and exported is not None:
            goal(f"{suite} PMD: rig_export within 1.1 x ours ({1.1 * ours:.3f})", exported, 1.1 * ours, False)
    for suite in SUITE_METHODS:
        base, exported = get(suite, "skinning_transfer", "pmd"), get(suite, "rig_export", "pmd")
        if base is not None and exported is not None:
            goal(f"{suite} PMD: rig_export better than skinning transfer ({base:.3f})", exported, base, False)
    for method in SUITE_METHODS["ablation"][1:]:
        for key in ("pmd", "els"):
            ours, other = get("ablation", "ours", key), get("ablation", method, key)
            if ours is not None and other is not None:
                goal(f"ablation {key.upper()}: ours better than {method} ({other:.3f})", ours, other, key == "els")
    return out


# ---------------------------------------------------------------------------------------------
# The report: JSON, Markdown, a picture
# ---------------------------------------------------------------------------------------------

def markdown(metrics: dict, record: dict) -> str:
    """The report as Markdown: one table per suite, ours beside the paper, the goals."""
    suites, paper = metrics["suites"], metrics["paper"]
    lines = [f"# Evaluation report ({metrics['profile']} profile)", "",
             f"`{record['command']}` on commit `{record['commit']}`, {record['machine']}, {record['date']}.",
             "PMD x100 (cm on a 1 m character), ELS in [0, 1]; every method on the same pairs; "
             "the do-nothing row is the rest mesh returned unchanged.", ""]
    for suite in SUITE_METHODS:
        table = suites.get(suite, {})
        if not table:
            lines += [f"## {suite}", "", "(no pairs: the characters are not there)", ""]
            continue
        ref = paper.get(suite) or (paper["ablation (MGN)"] if suite == "ablation" else {})
        lines += [f"## {suite}", "", "| method | PMD | ELS | pairs | paper PMD | paper ELS |", "|---|---|---|---|---|---|"]
        for method, row in table.items():
            p = ref.get(method, {})
            lines.append(f"| {method} | {row['pmd']:.2f} | {row['els']:.3f} | {row['pairs']} | "
                         f"{p.get('pmd', '')} | {p.get('els', '')} |")
        if suite in ("stylized", "clothed", "hippo"):
            others = ", ".join(f"{k} {v['pmd']} / {v['els']}" for k, v in ref.items() if k != "ours")
            where = {"stylized": "Mixamo", "clothed": "MGN", "hippo": "SMAL hippo"}[suite]
            lines.append(f"\nPaper's baselines on its {where} set (PMD / ELS): {others}.")
        lines.append("")
    lines += ["## parts (part accuracy, %)", "", "| suite | ours | ours_no_inverse |", "|---|---|---|"]
    for suite, row in suites.get("parts", {}).items():
        lines.append(f"| {suite} | {row.get('ours', float('nan')):.1f} | {row.get('ours_no_inverse', float('nan')):.1f} |")
    lines += [f"\nPaper (Mixamo): ours {paper['parts']['ours']}%, SPT {paper['parts']['SPT']}%, "
              f"NBS {paper['parts']['NBS']}%.", "", "## goals", "", "| goal | ours | met | short by |", "|---|---|---|---|"]
    for g in metrics["goals"]:
        short = "" if g["met"] else f"{g['short_by']:.3f}"
        lines.append(f"| {g['goal']} | {g['value']:.3f} | {'yes' if g['met'] else 'no'} | {short} |")
    lines += ["", "## per character", ""]
    for suite in ("stylized", "clothed", "real", *QUADRUPED_SUITES):
        for r in metrics["per_character"].get(suite, []):
            cells = ", ".join(f"{m} {v['pmd']:.2f}/{v['els']:.3f}" for m, v in r.items() if isinstance(v, dict))
            lines.append(f"- {suite} {r['character']}{' ' + r['clip'] if 'clip' in r else ''} ({r['pairs']} pairs): {cells}")
    return "\n".join(lines) + "\n"


def plot(metrics: dict, path) -> Path:
    """PMD and ELS per method, one group of bars per suite."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from zpt_lib.io import atomic_path

    suites = [s for s in SUITE_METHODS if metrics["suites"].get(s)]
    methods = list(dict.fromkeys(m for s in suites for m in metrics["suites"][s]))
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
    width = 0.8 / len(methods)
    for ax, key in zip(axes, ("pmd", "els")):
        for k, method in enumerate(methods):
            values = [metrics["suites"][s].get(method, {}).get(key, np.nan) for s in suites]
            ax.bar(np.arange(len(suites)) + k * width, values, width, label=method)
        ax.set_xticks(np.arange(len(suites)) + 0.4 - width / 2, suites)
        ax.set_ylabel({"pmd": "PMD x100 (lower is better)", "els": "ELS (higher is better)"}[key])
        if key == "els":
            ax.set_ylim(0.5, 1.0)
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def write_report(metrics: dict, folder, command: str | None = None) -> dict:
    """``eval.json`` (the record), ``eval.md`` and ``eval.png`` in ``folder``; returns the paths."""
    import json

    from zpt_lib.io import atomic_path
    from zpt_lib.records import write_record

    folder = Path(folder)
    json_path = write_record(folder / "eval.json", metrics, command)
    record = json.loads(json_path.read_text())
    md = folder / "eval.md"
    with atomic_path(md) as tmp:
        Path(tmp).write_text(markdown(metrics, record))
    return {"json": json_path, "markdown": md, "plot": plot(metrics, folder / "eval.png")}
