import numpy as np
import pytest

from zpt_lib.bvh import BVHError, read_bvh


def test_realdata_bvh_imports_every_frame(realdata):
    bvh = read_bvh(realdata / "cmu" / "131_01.bvh")
    assert bvh.n_frames == 994 and len(bvh.names) == 31 and round(bvh.fps) == 120
    assert bvh.names[:3] == ["Hips", "LHipJoint", "LeftHip"]
    lengths = None
    for frame in range(bvh.n_frames):
        _, pos = bvh.world(frame)
        assert np.all(np.isfinite(pos))
        bone = np.linalg.norm(pos[1:] - pos[bvh.parents[1:]], axis=1)
        lengths = bone if lengths is None else lengths
        assert np.allclose(bone, lengths, atol=1e-6)  # FK keeps every bone's length
    rest = bvh.rest_positions()
    head, toe = rest[bvh.names.index("Head")], rest[bvh.names.index("LeftToe")]
    assert head[1] > toe[1]  # y up


def test_bad_bvh_files(tmp_path):
    (tmp_path / "a.bvh").write_text("hello\n")
    with pytest.raises(BVHError, match="a.bvh: not a BVH file"):
        read_bvh(tmp_path / "a.bvh")
    (tmp_path / "b.bvh").write_text("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\n"
                                    "MOTION\nFrames: 2\nFrame Time: 0.1\n0 0 0\n0 0\n")
    with pytest.raises(BVHError, match="b.bvh: the motion rows"):
        read_bvh(tmp_path / "b.bvh")
    with pytest.raises(BVHError, match="no such file"):
        read_bvh(tmp_path / "missing.bvh")
