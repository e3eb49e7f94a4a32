"""Faces from Python: the vertices equal the `xface` command's, the arrays have the face's
shape, and errors carry the host's messages."""

import numpy as np
import pytest

import xface

BUILT_IN = ["raised-cosine", "rbf", "ffd"]
FRAMES = [30, 70]  # of joy.fap's 108: the smile rising, and held


def read_obj_vertices(path):
    with open(path) as obj:
        return np.array([[float(x) for x in line.split()[1:4]] for line in obj if line.startswith("v ")])


def cli_vertices(face, xface_cli, tmp_path, fap, frame, deformer):
    """What `xface deform --frame` writes, every mesh's OBJ in face vertex order."""
    out = tmp_path / f"{deformer}-{frame}.obj"
    xface_cli("deform", "--fap", str(fap), "--frame", str(frame), "--deformer", deformer, "-o", str(out))
    if len(face.meshes) == 1:
        return read_obj_vertices(out)
    parts = []
    for m, mesh in enumerate(face.meshes):
        stem = m if mesh["file"] is None else mesh["file"].rsplit("/", 1)[-1].rsplit(".", 1)[0]
        parts.append(read_obj_vertices(out.with_suffix(f".{stem}.obj")))
    return np.concatenate(parts)


@pytest.mark.parametrize("deformer", BUILT_IN)
def test_vertices_equal_the_cli_obj_output(deformer, joy, xface_cli, tmp_path):
    face = xface.Face.open(deformer=deformer)
    take = xface.read_fap(joy)
    moved = face.deform(take)
    assert moved.shape == (take.frames, len(face.rest), 3)
    assert moved.dtype == np.float32
    for frame in FRAMES:
        expected = cli_vertices(face, xface_cli, tmp_path, joy, frame, deformer)
        assert expected.shape == moved[frame].shape
        worst = np.abs(moved[frame] - expected).max()
        assert worst <= 1e-6 * face.size, f"{deformer} frame {frame}: off by {worst}"
        # The frame moved the face: equality is not both at rest.
        assert np.abs(moved[frame] - face.rest).max() > 1e-3 * face.size


def test_one_frame_is_vertices_by_three_and_matches_its_batch(joy):
    face = xface.Face.open()
    take = xface.read_fap(joy)
    batch = face.deform(take[60:63])
    single = face.deform(take.values[61])
    assert single.shape == (len(face.rest), 3)
    np.testing.assert_array_equal(single, batch[1])


def test_nan_is_rest_and_the_geometry_has_the_faces_shape():
    face = xface.Face.open()
    rest = face.deform(np.full(68, np.nan))
    # At rest but for the head's (identity) turn about its pivot, in float32.
    np.testing.assert_allclose(rest, face.rest, rtol=0, atol=1e-7 * face.size)
    assert face.triangles.shape[1] == 3 and face.triangles.max() < len(face.rest)
    assert face.feature_points["2.1"] < len(face.rest)
    units = face.fapu
    # A human face's proportions: eye separation about the mouth's width, the eyes further
    # above the nose than the nose above the mouth, an iris smaller than either.
    assert 0.7 < units["ES0"] / units["MW0"] < 1.3
    assert units["ENS0"] > units["MNS0"] > units["IRISD0"] > 0
    assert {r["deformer"] for r in face.regions} == {"raised-cosine"}


def test_open_jaw_lowers_the_chin():
    face = xface.Face.open()
    faps = np.full(68, np.nan)
    faps[2] = 400.0  # FAP 3, open_jaw, in MNS0/1024
    chin = face.feature_points["2.1"]
    drop = face.rest[chin, 1] - face.deform(faps)[chin, 1]
    # The standard: the chin's feature point moves 400 MNS0/1024 down.
    assert drop == pytest.approx(400 * face.fapu["MNS0"] / 1024, rel=0.02)


def test_visemes_and_expressions_play_from_their_arrays():
    face = xface.Face.open()
    faps = np.full((2, 68), np.nan)
    expression = np.array([[-1, 0, 0, 0, 0, 0], [1, 63, 0, 0, 0, 0]])  # none, then joy
    moved = face.deform(faps, expression=expression)
    np.testing.assert_allclose(moved[0], face.rest, rtol=0, atol=1e-7 * face.size)
    assert np.abs(moved[1] - face.rest).max() > 1e-3 * face.size


def test_bad_input_raises_the_hosts_messages():
    with pytest.raises(xface.XfaceError, match=r"unknown deformer `nope`.*known deformers: raised-cosine, rbf, ffd"):
        xface.Face.open(deformer="nope")
    face = xface.Face.open()
    with pytest.raises(xface.XfaceError, match=r"faps: expected 68 columns \(FAP 1 to 68\), found 67"):
        face.deform(np.zeros((3, 67)))
    faps = np.full(68, np.nan)
    faps[0] = 1.0
    with pytest.raises(xface.XfaceError, match=r"faps, frame 0: column 0 \(FAP 1\) is 1; FAP 1 and 2 are not numbers"):
        face.deform(faps)
    faps[0] = np.nan
    faps[5] = np.inf
    with pytest.raises(xface.XfaceError, match=r"faps, frame 0: column 5 \(FAP 6\) is inf; expected a finite number"):
        face.deform(faps)
    with pytest.raises(xface.XfaceError, match=r"viseme, frame 0: blend is 64; expected 0 to 63"):
        face.deform(np.full(68, np.nan), viseme=[1, 2, 64, 0])


def test_fit_recovers_the_faps_that_made_a_shape():
    face = xface.Face.open()
    faps = np.full(68, np.nan)
    faps[2] = 350.0  # FAP 3, open_jaw
    faps[30] = 120.0  # FAP 31, raise_l_i_eyebrow
    target = face.deform(faps)
    # Through this face's own deformation the shape is explained exactly, by those two FAPs.
    found = xface.fit(face, target, map="face")
    moved = {n + 1 for n, v in enumerate(found.faps) if abs(np.nan_to_num(v)) > 1.0}
    assert moved == {3, 31}
    assert found.faps[2] == pytest.approx(350.0, rel=1e-4)
    assert found.faps[30] == pytest.approx(120.0, rel=1e-4)
    assert found.rms_residual < 1e-6 * face.size
    assert all(abs(angle) < 1e-6 for angle in found.turn)
    # The standard's map asks each point to move by its own FAPs alone: the lips, which the
    # jaw's zone also moves, take FAPs of their own, and the two given come back as given.
    standard = xface.fit(face, target)
    assert standard.faps[2] == pytest.approx(350.0, rel=0.01)
    assert standard.faps[30] == pytest.approx(120.0, rel=0.01)
    per_frame = face.fit(np.stack([face.rest, target]), map="face")
    assert len(per_frame) == 2 and abs(np.nan_to_num(per_frame[0].faps)).max() < 1.0
