"""Speed: where the seconds go when a pose or a clip goes onto a character, today's path beside the fast one.

Everything runs on this machine's CPU threads, in this one run, on generated characters of the
*validation* pool (never the test pools) and validation clips:

* **cold**: ``zpt transfer`` as a new process, a new character of about 5k vertices (its shape
  fit not cached: a fresh ``ZPT_CACHE_DIR``), one frame of the CMU BVH: wall seconds (the median of
  3), and the seconds of each stage that ``-v`` prints; beside it the reference, the same command
  without the entry point's fast start and exit (``cold_reference``). Target: 4 s.
* **one pose**: ``zpt_lib.pipeline.transfer`` with test-time training on a prepared character,
  the median of 5. Target: 0.5 s.
* **clip**: a 100-frame validation clip onto the prepared character with test-time training, per
  frame (today's path) and tuned once for the clip (``transfer_clip(..., ttt_once=True)``), each
  scored against the character's GT rig (PMD, ELS). Target: 20 s, PMD and ELS within 2% of today's.
* **clip quality** of the fast path beyond that one clip: three more validation characters, each
  with a 50-frame validation clip of another motion, both paths, PMD and ELS.
* **large**: one pose onto a validation character of about 9.4k vertices subdivided twice (about
  150k vertices), a new process: wall seconds and peak memory (its maximum resident set).
  Targets: 30 s, 1 GB.
* **rig**: ``zpt rig`` of the 5k character with no clip (weights tuned on the motion library's poses).

    python benchmarks/speed.py            # -> benchmarks/results/speed.json
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._record import record  # noqa: E402

BVH = ROOT / "examples" / "realdata" / "cmu" / "131_01.bvh"
TARGETS = {"cold_seconds": 4.0, "one_pose_seconds": 0.5, "clip_seconds": 20.0, "large_seconds": 30.0,
           "large_peak_gb": 1.0, "clip_quality_within": 0.02}


def validation_character(near: int):
    """The first stylized validation character with within 20% of ``near`` vertices."""
    from data_gen import stylized

    for seed in stylized.pool_seeds("validation", 200):
        character = stylized.make_stylized(stylized.sample_recipe(seed, "validation"))
        if abs(character.n_vertices - near) <= 0.2 * near:
            return character
    raise RuntimeError(f"no validation character has about {near} vertices")


#: Runs the CLI in a new process as the ``zpt`` command does (its entry point ``run``, which spares
#: torch.compile's import and Python's teardown), or as before (``main`` alone: the reference).
_ENTRY = "import sys\nsys.argv[0] = 'zpt'\nfrom zpt_lib.cli import main, run\n{entry}"
ENTRIES = {"zpt": "run()", "reference": "sys.exit(main(sys.argv[1:]))"}


def run_zpt(args, cache, entry: str = "zpt") -> dict:
    """Run ``zpt ARGS -v`` as a new process: wall seconds, the stages it printed, its peak memory
    (GB, the kernel's account of that process, read when it is reaped)."""
    env = {**os.environ, "ZPT_CACHE_DIR": str(cache)}
    with tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        child = subprocess.Popen([sys.executable, "-c", _ENTRY.replace("{entry}", ENTRIES[entry]), *args, "-v"],
                                 stdout=subprocess.DEVNULL, stderr=err, text=True, env=env, cwd=ROOT)
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - start
        child.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        stderr = err.read()
    if child.returncode != 0:
        raise RuntimeError(f"zpt {' '.join(args)} failed:\n{stderr}")
    stages = {m.group(1): float(m.group(2)) for m in re.finditer(r"zpt: (.+?): ([0-9.]+) s", stderr)}
    return {"wall_seconds": wall, "stages": stages, "peak_gb": usage.ru_maxrss / 1024 ** 2}  # kB on Linux


def clip_paths(prepared, models, character, clip_rotations) -> dict:
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import transfer_clip
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    codes = encode(models.prior, clip_rotations)
    truth = pose_character(character, clip_rotations)
    out = {}
    for name, once in (("per_frame", False), ("once_per_clip", True)):
        start = time.perf_counter()
        posed = transfer_clip(prepared, codes, models=models, progress=False, frame="normalised", ttt_once=once)
        out[name] = {"seconds": time.perf_counter() - start, "pmd": pmd(posed, truth), "els": els(posed, truth, character.faces)}
    ref, fast = out["per_frame"], out["once_per_clip"]
    out["once_per_clip"]["pmd_ratio"] = fast["pmd"] / ref["pmd"]
    out["once_per_clip"]["els_ratio"] = fast["els"] / ref["els"]
    return out


def subdivided(character, times: int = 2):
    """The character's mesh subdivided ``times`` (each pass splits every edge: about 4x the vertices)."""
    import trimesh

    v, f = character.vertices, character.faces
    for _ in range(times):
        v, f = trimesh.remesh.subdivide(v, f)
    return v, f


def more_clips(models, count: int = 3, frames: int = 50) -> list:
    """Both clip paths on ``count`` more validation characters (under 10k vertices), one motion each."""
    from data_gen import stylized
    from data_gen.poses import clip_seeds, euler_to_rotmat, make_clip
    from zpt_lib.evaluate import without_rig
    from zpt_lib.pipeline import prepare

    rows, motions = [], ["dance", "kick", "squat"]
    for seed in stylized.pool_seeds("validation", 40)[1:]:
        character = stylized.make_stylized(stylized.sample_recipe(seed, "validation"))
        if character.n_vertices > 10_000:
            continue
        motion = motions[len(rows)]
        rotations = euler_to_rotmat(make_clip(motion, clip_seeds("validation", 1)[0], n_frames=frames).euler).float().numpy()
        result = clip_paths(prepare(without_rig(character), models), models, character, rotations)
        rows.append({"character": character.name, "vertices": character.n_vertices, "motion": motion, **result})
        print(f"  {character.name} {motion}: per frame {result['per_frame']['seconds']:.1f} s PMD {result['per_frame']['pmd']:.3f} "
              f"ELS {result['per_frame']['els']:.3f}; once {result['once_per_clip']['seconds']:.1f} s "
              f"PMD {result['once_per_clip']['pmd']:.3f} ELS {result['once_per_clip']['els']:.3f}")
        if len(rows) == count:
            break
    return rows


def main(argv=None) -> int:
    import torch

    from data_gen.poses import clip_seeds, euler_to_rotmat, make_clip
    from zpt_lib.evaluate import without_rig
    from zpt_lib.io import save_mesh
    from zpt_lib.pipeline import load_models, prepare, transfer
    from zpt_lib.prior import encode

    character = validation_character(5000)
    metrics = {"character": {"name": character.name, "vertices": character.n_vertices},
               "torch_threads": torch.get_num_threads(), "targets": TARGETS}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mesh = save_mesh(tmp / f"{character.name}.obj", character.vertices, character.faces)
        print(f"cold zpt transfer of a new {character.n_vertices}-vertex character, 3 times each way ...")
        runs = {"zpt": [], "reference": []}
        for i in range(3):  # interleaved: machine noise falls on both alike; a fresh cache each time
            for entry in runs:
                runs[entry].append(run_zpt(["transfer", str(mesh), "--pose-from", str(BVH), "--frame", "120",
                                            "-o", str(tmp / f"posed_{entry}_{i}.obj")], tmp / f"cache_{entry}_{i}", entry))
        median = lambda rows: sorted(rows, key=lambda r: r["wall_seconds"])[len(rows) // 2]  # noqa: E731
        metrics["cold"] = {**median(runs["zpt"]), "runs_seconds": [r["wall_seconds"] for r in runs["zpt"]]}
        metrics["cold_reference"] = {**median(runs["reference"]),
                                     "runs_seconds": [r["wall_seconds"] for r in runs["reference"]],
                                     "what": "the same command through main() alone: torch.compile's machinery imported, "
                                             "Python's teardown at the end"}
        print(f"  median {metrics['cold']['wall_seconds']:.1f} s (reference {metrics['cold_reference']['wall_seconds']:.1f} s)")
        print("zpt rig, no clip ...")
        metrics["rig"] = run_zpt(["rig", str(mesh), "-o", str(tmp / "rigged.glb")], tmp / "cache")
        print(f"  {metrics['rig']['wall_seconds']:.1f} s")
        large_v, large_f = subdivided(validation_character(9400))
        large = save_mesh(tmp / "large.obj", large_v, large_f)
        print(f"one pose onto a {len(large_v)}-vertex character, new process ...")
        metrics["large"] = {"vertices": int(len(large_v)), **run_zpt(
            ["transfer", str(large), "--pose-from", str(BVH), "--frame", "120", "-o", str(tmp / "large_posed.obj")],
            tmp / "cache")}
        print(f"  {metrics['large']['wall_seconds']:.1f} s, peak {metrics['large']['peak_gb']:.2f} GB")

    models = load_models()
    prepared = prepare(without_rig(character), models)
    clip = make_clip("walk", clip_seeds("validation", 1)[0], n_frames=100)
    rotations = euler_to_rotmat(clip.euler).float().numpy()
    code = encode(models.prior, rotations[50:51])[0]
    seconds = []
    for _ in range(5):
        start = time.perf_counter()
        transfer(prepared, code, models=models)
        seconds.append(time.perf_counter() - start)
    metrics["one_pose"] = {"median_seconds": statistics.median(seconds), "seconds": seconds}
    print(f"one pose with TTT, prepared: {metrics['one_pose']['median_seconds']:.2f} s")
    metrics["clip"] = clip_paths(prepared, models, character, rotations)
    for name, row in metrics["clip"].items():
        print(f"100-frame clip, TTT {name}: {row['seconds']:.1f} s, PMD {row['pmd']:.3f}, ELS {row['els']:.3f}")
    print("the fast path on more validation characters and motions ...")
    metrics["clip_more"] = more_clips(models)
    ratios = [r["once_per_clip"] for r in [metrics["clip"], *metrics["clip_more"]]]
    metrics["clip_quality"] = {"pmd_ratio_mean": float(np.mean([r["pmd_ratio"] for r in ratios])),
                               "pmd_ratio_max": float(np.max([r["pmd_ratio"] for r in ratios])),
                               "els_ratio_min": float(np.min([r["els_ratio"] for r in ratios]))}
    fast = metrics["clip"]["once_per_clip"]
    metrics["met"] = {
        "cold": metrics["cold"]["wall_seconds"] <= TARGETS["cold_seconds"],
        "one_pose": metrics["one_pose"]["median_seconds"] <= TARGETS["one_pose_seconds"],
        "clip": fast["seconds"] <= TARGETS["clip_seconds"]
        and metrics["clip_quality"]["pmd_ratio_max"] <= 1 + TARGETS["clip_quality_within"]
        and metrics["clip_quality"]["els_ratio_min"] >= 1 - TARGETS["clip_quality_within"],
        "large": metrics["large"]["wall_seconds"] <= TARGETS["large_seconds"]
        and (metrics["large"]["peak_gb"] or 0) <= TARGETS["large_peak_gb"],
    }
    print("targets met:", ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in metrics["met"].items()))
    print("wrote", record("speed", metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
