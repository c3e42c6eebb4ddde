"""The main job (``make demo``): a real character strikes the poses of a real clip, no rig used.

The Knight of Quaternius' CC0 pack (vendored in ``examples/realdata/``; no real mesh is in any
training set) is given as a bare mesh, its rig removed, and takes the frames of its own walk: the
pose of each frame is read off the clip's skeleton (joint positions -> a pose code), and the file's
own skinning at that frame is the ground truth, used for scoring only. Beside ours: doing nothing
(the rest mesh) and skinning transfer (a human body's weights copied by nearest point), on the
same frames. Written to ``out/demo/``:

* ``posed.obj``: the character in the frame that moves it most (its own vertex order and axes);
* ``clip/``: one OBJ per frame and ``clip/<name>.glb``, the animated clip for Blender or three.js;
* ``scene.html``: an interactive 3D scene (rest, ours, GT) to open in a browser;
* ``strip.png``: rest | GT | ours | skinning transfer, seen from the side-front so the stride shows.

    python scripts/demo.py [--character quaternius/KnightCharacter.glb] [--clip NAME] [--frames 24]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

METHODS = {"do_nothing": "do nothing (rest)", "skinning_transfer": "skinning transfer",
           "ours_no_ttt": "ours without TTT", "ours": "ours (with TTT)"}
#: The strip's view: each mesh turned about its vertical axis, so a walk's stride (in depth) shows.
STRIP_TURN_DEGREES = -50.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="ZPT demo: a real character posed by its own clip, without its rig")
    parser.add_argument("--character", default="quaternius/KnightCharacter.glb",
                        help="a rigged, animated glTF under examples/realdata/ (its rig is used for scoring only)")
    parser.add_argument("--clip", default=None, help="the clip to play (default: the first whose name has 'Walk')")
    parser.add_argument("--frames", type=int, default=24, help="frames taken over the clip")
    parser.add_argument("--out", default=str(ROOT / "out" / "demo"))
    parser.add_argument("--checkpoints", default=str(ROOT / "checkpoints"))
    args = parser.parse_args(argv)

    import numpy as np

    from data_gen.bodies import anny_model  # noqa: F401  (Anny before any 3D view: REFERENCE.md)
    from zpt_lib.baselines import SkinningTransfer
    from zpt_lib.config import REALDATA
    from zpt_lib.evaluate import Context, posed_by_methods, real_characters, real_frames, score, without_rig
    from zpt_lib.io import save_animated_glb, save_mesh, save_sequence
    from zpt_lib.pipeline import load_models, prepare
    from zpt_lib.rest import describe_rest

    found = real_characters([args.character])
    if not found:
        print(f"demo: error: {REALDATA / args.character}: no such rigged character", file=sys.stderr)
        return 3
    character = found[0]
    rig = character.meta["rig"]
    clips = list(rig.clips)
    clip = args.clip or next((c for c in clips if "walk" in c.lower()), clips[0] if clips else None)
    if clip not in clips:
        print(f"demo: error: {args.character} has no clip {clip!r} (it has: {', '.join(clips) or 'none'})",
              file=sys.stderr)
        return 3
    duration = rig.clip_duration(clip)
    times = np.linspace(0, duration, args.frames, endpoint=False)
    print(f"character: {args.character} ({character.n_vertices} vertices, {len(rig.joint_names)} bones, "
          f"CC0; never in training)")
    print(f"clip: its own '{clip}', {args.frames} frames over {duration:.2f} s")

    models = load_models(args.checkpoints)
    ctx = Context(models, None, SkinningTransfer.from_subject(models.driving_body))
    truth, codes = real_frames(character, clip, times, models.prior)  # GT: the file's own skinning
    bare = without_rig(character)  # what the method is given: the mesh, nothing else
    prepared = {"ours": prepare(bare, models)}
    ours = prepared["ours"]
    print("shape code and parts: " + (f"from the cache (the fit took {ours.seconds:.1f} s when first run)"
                                      if ours.meta.get("cached") else f"fitted in {ours.seconds:.1f} s"))
    print(describe_rest(ours.rest, models.prior))  # the Knight rests with its arms hanging
    posed = posed_by_methods(ctx, bare, codes, tuple(METHODS), prepared)
    scores = score(posed, truth, character.faces)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    moving = int(np.argmax(np.linalg.norm(truth - character.vertices, axis=-1).mean(-1)))  # the frame that moves most
    ours = posed["ours"]
    file_frames = np.stack([character.vertices_in_file_frame(v) for v in ours])
    save_mesh(out / "posed.obj", file_frames[moving], character.faces)
    clip_dir = out / "clip"
    if clip_dir.exists():
        import shutil

        shutil.rmtree(clip_dir)  # the demo's own output of an earlier run
    name = Path(args.character).stem
    save_sequence(clip_dir, file_frames, character.faces)
    save_animated_glb(clip_dir / f"{name}.glb", character.vertices_in_file_frame(), character.faces, file_frames,
                      fps=args.frames / duration)
    _pictures(out, character, truth[moving], posed, moving)

    print(f"\n{'':<22}{'PMD':>8}{'ELS':>8}   over the {args.frames} frames, against the file's own skinning")
    for method, label in METHODS.items():
        print(f"{label:<22}{scores[method]['pmd']:>8.2f}{scores[method]['els']:>8.3f}")
    print("(PMD x100: centimetres on a 1 m character; ELS: 1 = every edge keeps its length)")
    print(f"\nwrote {out}/posed.obj (frame {moving}), {clip_dir}/ ({args.frames} OBJ + {name}.glb), "
          f"{out}/scene.html, {out}/strip.png")
    return 0


def _pictures(out, character, gt, posed, frame):
    """The PNG strip (rest | GT | ours | skinning transfer, turned) and the interactive HTML scene."""
    import pyvista as pv

    from zpt_lib import viz

    turn = lambda v: viz.turned(v, STRIP_TURN_DEGREES)  # noqa: E731
    faces = character.faces
    viz.gallery([(turn(character.vertices), faces, None), (turn(gt), faces, None),
                 (turn(posed["ours"][frame]), faces, None), (turn(posed["skinning_transfer"][frame]), faces, None)],
                path=out / "strip.png", titles=["at rest (given)", "GT: its own rig", "ours (with TTT)",
                                                "skinning transfer"])
    plotter = pv.Plotter(off_screen=True, window_size=(1000, 600))
    for offset, vertices, color in ((-1.2, character.vertices, "#d9c3a5"), (0.0, posed["ours"][frame], "#d9c3a5"),
                                    (1.2, gt, "#99aabb")):
        viz.add_character(plotter, turn(vertices), faces, offset=(offset, 0, 0), color=color)
    plotter.camera_position = "xy"
    viz.export_scene(plotter, out / "scene.html", ["at rest (given)", "ours (with TTT)", "GT: its own rig"])
    plotter.close()


if __name__ == "__main__":
    sys.exit(main())
