"""The main job (``make demo``): pose a character nobody rigged like a human in a motion clip.

A stylized character from the generated *test* pool (never seen in training) takes every frame
of a held-out walk clip (generated, no real data needed), with test-time training. Written to
``out/demo/``:

* ``posed.obj``: the character in the clip's middle frame (its own vertex order);
* ``clip/``: one OBJ per frame and ``clip/<name>.glb``, the animated clip (vertex animation);
* ``scene.html``: an interactive 3D scene (rest, result, GT) to open in a browser;
* ``strip.png``: source pose | character at rest | result.

and the PMD / ELS of the result against the character's GT rig (evaluation only) are printed.

    python scripts/demo.py [--seed 40001] [--motion walk] [--out out/demo]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="ZPT demo: a held-out clip onto an unseen stylized character")
    parser.add_argument("--seed", type=int, default=None, help="stylized test-pool seed (default: the pool's 2nd)")
    parser.add_argument("--motion", default="walk", help="motion of the held-out clip (walk, run, jump, ...)")
    parser.add_argument("--frames", type=int, default=48, help="frames of the clip")
    parser.add_argument("--out", default=str(ROOT / "out" / "demo"))
    parser.add_argument("--checkpoints", default=str(ROOT / "checkpoints"))
    args = parser.parse_args(argv)

    import numpy as np

    from data_gen.bodies import anny_model  # noqa: F401  (Anny before any 3D view: REFERENCE.md)
    from data_gen.poses import clip_seeds, make_clip
    from data_gen.stylized import make_stylized, pool_seeds, sample_recipe
    from zpt_lib.io import save_animated_glb, save_mesh, save_sequence
    from zpt_lib.metrics import els, pmd
    from zpt_lib.pipeline import load_models, prepare, transfer_clip
    from zpt_lib.prior import encode
    from zpt_lib.skeleton import pose_character

    out = Path(args.out)
    seed = args.seed if args.seed is not None else pool_seeds("test", 2)[1]
    character = make_stylized(sample_recipe(seed, "test"))
    clip = make_clip(args.motion, clip_seeds("test", 1)[0], n_frames=args.frames)
    rotations = clip.rotations().float().numpy()
    print(f"character: {character.name} ({character.n_vertices} vertices; "
          f"accessories: {', '.join(character.meta['accessories']) or 'none'})")
    print(f"clip: held-out '{clip.motion}' (seed {clip.seed}), {clip.n_frames} frames")

    models = load_models(args.checkpoints)
    codes = encode(models.prior, rotations)
    prepared = prepare(character, models)
    print(f"prepared in {prepared.seconds:.1f} s (shape code and parts)")
    frames = transfer_clip(prepared, codes, ttt=True, models=models, frame="normalised")
    plain = transfer_clip(prepared, codes, ttt=False, models=models, frame="normalised", progress=False)
    gt = pose_character(character, rotations)
    rest = np.broadcast_to(character.vertices, gt.shape)

    out.mkdir(parents=True, exist_ok=True)
    mid = clip.n_frames // 2
    file_frames = np.stack([character.vertices_in_file_frame(v) for v in frames])
    save_mesh(out / "posed.obj", file_frames[mid], character.faces)
    clip_dir = out / "clip"
    if clip_dir.exists():
        import shutil

        shutil.rmtree(clip_dir)  # the demo's own output of an earlier run
    save_sequence(clip_dir, file_frames, character.faces)
    save_animated_glb(clip_dir / f"{character.name}.glb", character.vertices_in_file_frame(), character.faces,
                      file_frames, fps=clip.fps)
    _pictures(out, character, models, codes[mid], frames[mid], gt[mid])

    print(f"\n{'':<22}{'PMD':>8}{'ELS':>8}")
    for name, posed in (("with TTT", frames), ("without TTT", plain), ("do nothing (rest)", rest)):
        print(f"{name:<22}{pmd(posed, gt):>8.2f}{els(posed, gt, character.faces):>8.3f}")
    print("(PMD x100: centimetres on a 1 m character; ELS: 1 = every edge keeps its length)")
    print(f"\nwrote {out}/posed.obj, {clip_dir}/ ({clip.n_frames} OBJ + {character.name}.glb), "
          f"{out}/scene.html, {out}/strip.png")
    return 0


def _pictures(out, character, models, code, result, gt):
    """The PNG strip (source pose | rest | result) and the interactive HTML scene."""
    import pyvista as pv
    import torch

    from zpt_lib import viz
    from zpt_lib.io import atomic_path
    from zpt_lib.skeleton import pose_character

    body = models.driving_body
    with torch.no_grad():
        rotations = models.prior.decode(torch.as_tensor(code[None]))[0].numpy()
    source = pose_character(_rigged(body), rotations)
    viz.gallery([(source, body.faces, None), (character.vertices, character.faces, None),
                 (result, character.faces, None)], path=out / "strip.png",
                titles=["source pose", "character at rest", "result (with TTT)"])
    plotter = pv.Plotter(off_screen=True, window_size=(1000, 600))
    viz.add_character(plotter, character.vertices, character.faces, offset=(-1.2, 0, 0))
    viz.add_character(plotter, result, character.faces)
    viz.add_character(plotter, gt, character.faces, offset=(1.2, 0, 0), color="#99aabb")
    plotter.add_text("rest | result | GT rig (evaluation only)", font_size=10)
    plotter.camera_position = "xy"
    with atomic_path(out / "scene.html") as tmp:
        plotter.trame.export_html(str(tmp))  # a standalone page (REFERENCE.md)
    plotter.close()


def _rigged(subject):
    """A Character view of the driving body (for LBS)."""
    from zpt_lib.character import Character

    return Character(subject.vertices, subject.faces, skin_weights=subject.skin_weights, joints=subject.rig_joints,
                     joint_parents=subject.rig_parents)


if __name__ == "__main__":
    sys.exit(main())
