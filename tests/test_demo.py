"""``make demo``'s job, small: the real character posed by its own clip, scored, written."""

import subprocess
import sys

from zpt_lib.config import REPO_ROOT


def test_the_demo_poses_a_real_character_and_scores_it(tmp_path, realdata):
    out = tmp_path / "demo"
    done = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "demo.py"), "--frames", "2", "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO_ROOT)
    assert done.returncode == 0, done.stderr
    assert "quaternius/KnightCharacter.glb" in done.stdout
    rows = {line[:22].strip(): line[22:].split() for line in done.stdout.splitlines() if line[:22].strip() in
            ("do nothing (rest)", "skinning transfer", "ours without TTT", "ours (with TTT)")}
    assert len(rows) == 4 and all(0 < float(pmd) < 100 and 0 < float(els) <= 1 for pmd, els in rows.values())
    for name in ("posed.obj", "scene.html", "strip.png", "clip/KnightCharacter.glb", "clip/frame_0001.obj"):
        assert (out / name).is_file() and (out / name).stat().st_size > 1000, name
    page = (out / "scene.html").read_text()  # the captions survive the HTML export
    assert "bar.id = 'zpt-captions'" in page and "ours (with TTT)" in page and "GT: its own rig" in page


def test_the_demo_names_a_missing_clip(tmp_path):
    done = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "demo.py"), "--clip", "Moonwalk", "--out",
                           str(tmp_path)], capture_output=True, text=True, cwd=REPO_ROOT)
    assert done.returncode == 3 and "no clip 'Moonwalk'" in done.stderr and "Walking" in done.stderr
    assert not any(tmp_path.iterdir())
