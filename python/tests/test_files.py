"""The files the host reads, from Python: FAP files both ways, `.fdp`, phonemes, ARKit."""

import numpy as np
import pytest

import xface
from conftest import REPO, SHARED, need

DIALECTS = REPO / "tests" / "data" / "dialects"


def test_fap_read_write_read_round_trip(joy, tmp_path):
    take = xface.read_fap(joy)
    assert take.frames == 108 and take.fps == 25.0
    # joy.fap's mask sets FAPs 3-26, 39-42, 48-60 and 63 on every frame.
    set_faps = [n for n in range(3, 69) if not np.isnan(take.fap(n)).any()]
    assert set_faps == [*range(3, 27), *range(39, 43), *range(48, 61), 63]
    assert np.isnan(take.values[:, [n - 1 for n in range(3, 69) if n not in set_faps]]).all()
    assert (take.viseme == -1).all() and (take.expression == -1).all()
    out = tmp_path / "joy-again.fap"
    xface.write_fap(out, take)
    again = xface.read_fap(out)
    np.testing.assert_array_equal(again.values, take.values)
    assert again.fps == take.fps and again.name == "xface-rs"


def test_visemes_expressions_and_gaps_survive_a_round_trip(tmp_path):
    values = np.full((4, 68), np.nan)
    values[0, 2] = 120.0
    values[2, 30] = -17.0
    none = -1  # a frame without a viseme or an expression: a row of -1
    viseme = np.array([[1, 5, 40, 0], [none] * 4, [14, 0, 63, 1], [none] * 4])
    expression = np.array([[none] * 6, [2, 63, 5, 10, 1, 0], [none] * 6, [6, 1, 0, 0, 0, 1]])
    take = xface.Take(values, fps=30.0, viseme=viseme, expression=expression)
    out = tmp_path / "gaps.fap"
    xface.write_fap(out, take)
    again = xface.read_fap(out)
    np.testing.assert_array_equal(again.values, values)
    np.testing.assert_array_equal(again.viseme, viseme)
    np.testing.assert_array_equal(again.expression, expression)
    assert again.fps == 30.0


def test_write_fap_keeps_an_existing_file_unless_forced(joy, tmp_path):
    out = tmp_path / "kept.fap"
    out.write_text("mine")
    take = xface.read_fap(joy)
    with pytest.raises(xface.XfaceError, match="exists"):
        xface.write_fap(out, take)
    assert out.read_text() == "mine"
    xface.write_fap(out, take, force=True)
    assert xface.read_fap(out).frames == 108


def test_a_bad_fap_file_raises_with_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.fap"
    mask = " ".join(["0", "0", "1"] + ["0"] * 65)
    bad.write_text(f"2.1 bad 25 2\n{mask}\n0 100\n{mask}\n1 ten\n")
    with pytest.raises(xface.XfaceError) as raised:
        xface.read_fap(bad)
    assert str(raised.value) == f"{bad}:5:3: expected a finite number for FAP 3 (open_jaw), found `ten`"


def test_held_fills_a_gap_with_the_last_value():
    values = np.full((4, 68), np.nan)
    values[1, 2] = 5.0
    values[3, 2] = 7.0
    held = xface.Take(values).held()
    np.testing.assert_array_equal(held.fap(3), [np.nan, 5.0, 5.0, 7.0])


def test_an_fdp_file_reads_its_points_zones_and_influences():
    fdp = xface.read_fdp(need(SHARED / "data" / "xface" / "alice.fdp", "Xface's alice.fdp"))
    assert fdp["version"] == "0.2"
    assert set(fdp["fapu"]) == {"ES0", "IRISD0", "ENS0", "MNS0", "MW0"}
    names = [p["name"] for p in fdp["points"]]
    assert "2.1" in names
    chin = fdp["points"][names.index("2.1")]
    assert len(chin["indices"]) > 0 and chin["indices"].dtype == np.uint32
    assert all(3 <= fap <= 68 for _, fap, _ in chin["influences"])


def test_phonemes_read_with_their_times():
    pho = xface.read_phonemes(DIALECTS / "hello-furhat.pho")
    assert pho.format == "furhat"
    assert len(pho.symbols) == len(pho.starts) == len(pho.ends) > 0
    assert (pho.ends > pho.starts).all() and (pho.starts[1:] >= pho.starts[:-1]).all()
    with pytest.raises(xface.XfaceError, match="name the format"):
        xface.read_phonemes(DIALECTS / "ambiguous.pho")
    with pytest.raises(xface.XfaceError, match="known formats: xface"):
        xface.read_phonemes(DIALECTS / "ambiguous.pho", format="nope")


def test_an_arkit_take_reads_as_columns_over_time():
    take = xface.read_arkit(DIALECTS / "livelink-expressions.csv")
    assert take.values.shape == (len(take.times), len(take.columns))
    assert take.times[0] == 0.0 and (np.diff(take.times) > 0).all()
    assert "JawOpen" in take.columns
    assert take.column("JawOpen").max() > 0.1


def test_play_samples_files_as_the_player_does(joy):
    face = xface.Face.open()
    played = face.play(fap=joy)
    np.testing.assert_array_equal(played.values, xface.read_fap(joy).held().values)
    spoken = face.play(pho=DIALECTS / "hello-furhat.pho", fps=25)
    assert spoken.fps == 25.0 and spoken.frames > 10
    # Phonemes play as visemes on the built-in head.
    assert (spoken.viseme[:, 0] > 0).any() or spoken.weights
