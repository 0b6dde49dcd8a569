"""Tests of armocap.io.readers and armocap.io.writers: round trips, Motive specifics, bad input."""

from __future__ import annotations

import bz2
import dataclasses
import gzip
import lzma
import struct
from pathlib import Path

import numpy as np
import pytest

import c3d_util as u
from armocap.errors import DataError
from armocap.io.common import FORMATS, LENGTH_UNITS, Recording
from armocap.io.readers import describe, detect_format, main, read_recording
from armocap.io.writers import write_c3d, write_optitrack_csv, write_trc, write_vicon_csv

RATE = 100.0
N_FRAMES = 60
LABELS = ("el_in", "el_out", "el_tip", "wr_th", "wr_pi", "hand")
GAPS = {"el_out": slice(10, 14), "wr_pi": slice(0, 3), "hand": slice(55, 60)}

# Stated tolerances (metres): text formats carry 6 decimals in the file unit, float C3D is
# float32 (~1e-7 relative); integer C3D rounds to POINT:SCALE / 2 (checked per file below).
TEXT_TOL = 1e-6
FLOAT_C3D_TOL = 1e-6


def trajectory(n_frames: int = N_FRAMES, rate: float = RATE) -> tuple[np.ndarray, dict]:
    """A smooth arm-like movement: times (s) and label -> (n_frames, 3) metres, with gaps."""
    t = np.arange(n_frames) / rate
    positions = {}
    for i, label in enumerate(LABELS):
        phase = 0.3 * i
        positions[label] = np.stack(
            [
                0.25 + 0.05 * i + 0.10 * np.sin(2 * np.pi * 0.8 * t + phase),
                1.10 + 0.08 * np.cos(2 * np.pi * 0.5 * t + phase),
                0.30 + 0.02 * i + 0.05 * np.sin(2 * np.pi * 1.1 * t),
            ],
            axis=1,
        )
    for label, gap in GAPS.items():
        positions[label][gap] = np.nan
    return t, positions


def stacked(positions: dict) -> np.ndarray:
    return np.stack([positions[label] for label in LABELS], axis=1)


def check_round_trip(recording: Recording, t: np.ndarray, positions: dict, tol: float) -> None:
    assert recording.labels == LABELS
    assert recording.rate == pytest.approx(RATE)
    got, want = recording.positions(LABELS), stacked(positions)
    assert got.shape == (N_FRAMES, len(LABELS), 3)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))  # gaps exactly in place
    assert np.nanmax(np.abs(got - want)) <= tol
    np.testing.assert_allclose(recording.times(), t, atol=1e-6)
    data = recording.data
    assert list(data.columns) == ["frame", "t", "label", "x", "y", "z"]
    assert data["frame"].dtype == np.int64 and data["t"].dtype == np.float64
    assert all(data[c].dtype == np.float64 for c in "xyz")
    assert list(data["label"][: len(LABELS)]) == list(LABELS)
    assert data["frame"].is_monotonic_increasing and len(data) == N_FRAMES * len(LABELS)


# ---------------------------------------------------------------------------------------------
# Round trips
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("units", ["mm", "cm", "m"])
@pytest.mark.parametrize(
    "writer, ext, fmt", [(write_optitrack_csv, "csv", "optitrack_csv"), (write_trc, "trc", "trc")]
)
def test_text_round_trip(tmp_path, writer, ext, fmt, units):
    t, positions = trajectory()
    path = tmp_path / f"trial.{ext}"
    writer(path, t, positions, units=units, rate=RATE)
    recording = read_recording(path, trial="t1")
    assert recording.format == fmt and recording.source_units == units
    assert recording.meta["trial"] == "t1" and recording.path == path
    check_round_trip(recording, t, positions, TEXT_TOL)


@pytest.mark.parametrize("units", ["mm", "cm", "m"])
@pytest.mark.parametrize("integer", [False, True])
def test_c3d_round_trip(tmp_path, units, integer):
    t, positions = trajectory()
    path = tmp_path / "trial.c3d"
    write_c3d(path, t, positions, units=units, rate=RATE, integer=integer)
    recording = read_recording(path)
    assert recording.format == "c3d" and recording.source_units == units
    scale = recording.meta["point_scale"]
    if integer:
        assert recording.meta["storage"] == "integer" and scale > 0
        # int16 storage: round-off at most half a step, POINT:SCALE / 2 in file units
        tol = 0.5 * scale * LENGTH_UNITS[units] * 1.001
        assert tol < 5e-5  # 0.05 mm for an arm-sized volume
        assert struct.unpack_from("<f", path.read_bytes(), 12)[0] == pytest.approx(scale)
    else:
        assert recording.meta["storage"] == "float" and scale < 0
        tol = FLOAT_C3D_TOL
    check_round_trip(recording, t, positions, tol)
    assert recording.meta["software"] == "armocap"
    assert recording.meta["n_occluded"] == sum(g.stop - g.start for g in GAPS.values())


@pytest.mark.parametrize("integer", [False, True])
def test_c3d_analog(tmp_path, integer):
    t, positions = trajectory()
    rng = np.random.default_rng(1)
    analog = np.column_stack(
        [np.sin(np.arange(N_FRAMES * 10) / 7.0) * 2.5, rng.normal(scale=0.2, size=N_FRAMES * 10)]
    )
    path = tmp_path / "trial.c3d"
    write_c3d(path, t, positions, rate=RATE, integer=integer, analog=analog, analog_rate=1000.0)
    recording = read_recording(path)
    assert recording.meta["analog_rate"] == pytest.approx(1000.0)
    assert recording.meta["analog_labels"] == ["analog_1", "analog_2"]
    got = recording.meta["analog"]
    assert got.shape == analog.shape
    # float: float32 round-off; integer: half a step of each channel's ANALOG:SCALE
    tol = np.abs(analog).max(axis=0) / 32000 * 0.5 * 1.001 if integer else 1e-6
    assert np.all(np.abs(got - analog).max(axis=0) <= tol)
    check_round_trip(recording, t, positions, 5e-5 if integer else FLOAT_C3D_TOL)


def test_c3d_without_analog_has_empty_analog(tmp_path):
    t, positions = trajectory()
    write_c3d(tmp_path / "a.c3d", t, positions, rate=RATE)
    meta = read_recording(tmp_path / "a.c3d").meta
    assert meta["analog"].size == 0 and meta["analog_labels"] == [] and meta["analog_rate"] is None


def test_writers_are_atomic_and_leave_no_temporary_files(tmp_path):
    t, positions = trajectory()
    write_trc(tmp_path / "a.trc", t, positions, rate=RATE)
    write_optitrack_csv(tmp_path / "a.csv", t, positions, rate=RATE)
    write_c3d(tmp_path / "a.c3d", t, positions, rate=RATE, integer=True)
    write_c3d(tmp_path / "a.c3d", t, positions, rate=RATE)  # overwrite in place
    bad = dict(positions, hand=np.zeros((3, 3)))
    with pytest.raises(DataError, match="hand"):
        write_trc(tmp_path / "b.trc", t, bad, rate=RATE)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.c3d", "a.csv", "a.trc"]


# ---------------------------------------------------------------------------------------------
# Motive CSV specifics
# ---------------------------------------------------------------------------------------------


def test_motive_rigid_bodies_markers_and_unlabeled(tmp_path):
    t, positions = trajectory()
    body = {
        f"Shoulder:Marker{i}": positions[label] + [0.0, 0.3, 0.0]
        for i, label in enumerate(("el_in", "el_out", "el_tip"), start=1)
    }
    markers = {**body, "RElbowIn": positions["wr_th"], "Unlabeled 1234": positions["hand"]}
    path = tmp_path / "take.csv"
    write_optitrack_csv(
        path, t, markers, rate=RATE, units="mm", take_name="Take 007", rigid_bodies={"Shoulder": list(body)}
    )
    text = path.read_text().splitlines()
    assert text[2].split(",")[2:4] == ["Rigid Body", "Rigid Body"]
    assert "Rigid Body Marker" in text[2]
    recording = read_recording(path)
    # the Marker columns, the rigid-body position; no duplicate for the Rigid Body Marker columns
    assert recording.labels == ("Shoulder", *body, "RElbowIn", "Unlabeled 1234")
    assert recording.meta["rigid_bodies"] == {"Shoulder": list(body)}
    assert recording.meta["unlabeled"] == ["Unlabeled 1234"] and recording.meta["solved_only"] == []
    assert recording.meta["take_name"] == "Take 007"
    got = recording.positions(list(body))
    np.testing.assert_array_equal(np.isnan(got), np.isnan(np.stack(list(body.values()), 1)))
    # the pivot is the markers' centroid while all are seen
    centre = np.mean(list(body.values()), axis=0)
    seen = ~np.isnan(centre).any(axis=1)
    pivot = recording.positions(["Shoulder"])[:, 0]
    np.testing.assert_allclose(pivot[seen], centre[seen], atol=1e-6)
    assert np.isnan(pivot[~seen]).all()  # only 2 of 3 markers seen: not tracked


def test_motive_rigid_body_pose_is_the_true_motion(tmp_path):
    """The writer's solved rigid body: quaternion (x, y, z, w) and pivot of a known motion."""
    n = 50
    t = np.arange(n) / RATE
    angle = 0.8 * t
    local = np.array([[0.05, 0, 0], [0, 0.07, 0], [0, 0, 0.04], [0.03, 0.03, 0.01]])
    local -= local.mean(axis=0)
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.zeros((n, 3, 3))
    rotation[:, 0, 0], rotation[:, 0, 1], rotation[:, 1, 0], rotation[:, 1, 1] = c, -s, s, c
    rotation[:, 2, 2] = 1
    pivot = np.stack([t, np.ones(n), np.zeros(n)], axis=1)
    points = np.einsum("nab,kb->nka", rotation, local) + pivot[:, None]
    markers = {f"Arm:Marker{i + 1}": points[:, i].copy() for i in range(4)}
    markers["Arm:Marker1"][10:20] = np.nan  # 3 markers left: still tracked
    path = tmp_path / "pose.csv"
    write_optitrack_csv(path, t, markers, units="m", rate=RATE, rigid_bodies={"Arm": list(markers)})
    rows = [line.split(",") for line in path.read_text().splitlines()[7:]]
    quaternion = np.array([[float(x) for x in row[2:6]] for row in rows])
    expected = np.stack([0 * angle, 0 * angle, np.sin(angle / 2), np.cos(angle / 2)], axis=1)
    np.testing.assert_allclose(quaternion, expected, atol=1e-6)
    np.testing.assert_allclose(read_recording(path).positions(["Arm"])[:, 0], pivot, atol=1e-6)


MOTIVE_REAL = """\
Format Version,1.23,Take Name,sept-18_arm,Take Notes,,Capture Frame Rate,100.000000,Export \
Frame Rate,100.000000,Capture Start Time,2019-09-18 04.30.02.695 PM,Total Frames in Take,3,\
Total Exported Frames,3,Rotation Type,Quaternion,Length Units,Meters,Coordinate Space,Global

,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,\
Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,Bone,Bone,Bone,Marker,\
Marker,Marker
,Name,device02,device02,device02,device02,device02,device02,device02,device02,\
device02:Marker1,device02:Marker1,device02:Marker1,device02:Marker1,Skel:Hip,Skel:Hip,Skel:Hip,\
Unlabeled 2001,Unlabeled 2001,Unlabeled 2001
,ID,"9E20","9E20","9E20","9E20","9E20","9E20","9E20","9E20","9E20:1","9E20:1","9E20:1","9E20:1",\
1,1,1,2001,2001,2001
,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,Position,\
Position,Position,Marker Quality,Position,Position,Position,Position,Position,Position
Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z,,X,Y,Z,X,Y,Z
72210,722.1,0.13,-0.97,-0.11,0.12,0.142319,0.160392,2.000101,0.000113,0.15,0.16,2.01,1,0,0,0,,,
72211,722.11,0.08,-0.97,-0.09,0.16,0.137245,0.163749,1.971917,0.000105,0.14,0.17,1.98,1,0,0,0,\
1.5,0.5,0.25
72212,722.12,,,,,,,,,,,,,0,0,0,1.5,0.5,0.26
"""


def test_motive_real_layout(tmp_path):
    """A hand-made file in the exact layout of a Motive 2.x export (quoted IDs, empty axis cell
    of 'Mean Marker Error', file frames not starting at 0, a Bone, an unlabeled marker)."""
    path = tmp_path / "real.csv"
    path.write_text(MOTIVE_REAL)
    recording = read_recording(path)
    assert recording.labels == ("device02", "device02:Marker1", "Unlabeled 2001")
    assert recording.meta["solved_only"] == ["device02:Marker1"]  # no Marker of that name
    assert recording.meta["ignored_types"] == ["Bone"]
    assert recording.meta["first_file_frame"] == 72210 and recording.source_units == "m"
    np.testing.assert_allclose(recording.times(), [722.1, 722.11, 722.12])
    xyz = recording.positions(["device02", "Unlabeled 2001"])
    np.testing.assert_allclose(xyz[0, 0], [0.142319, 0.160392, 2.000101])
    assert np.isnan(xyz[2, 0]).all() and np.isnan(xyz[0, 1]).all()
    np.testing.assert_allclose(xyz[2, 1], [1.5, 0.5, 0.26])
    assert list(recording.data["frame"].unique()) == [0, 1, 2]


@pytest.mark.parametrize("writer, ext", [(write_optitrack_csv, "csv"), (write_trc, "trc")])
def test_windows_line_ends_and_byte_order_mark(tmp_path, writer, ext):
    t, positions = trajectory()
    path = tmp_path / f"win.{ext}"
    writer(path, t, positions, rate=RATE)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes().replace(b"\n", b"\r\n"))
    check_round_trip(read_recording(path), t, positions, TEXT_TOL)


def test_trc_nan_text_marks_gaps(tmp_path):
    t, positions = trajectory()
    path = tmp_path / "a.trc"
    write_trc(path, t, positions, rate=RATE)
    lines = path.read_text().splitlines()
    cells = lines[6].split("\t")
    cells[2:5] = ["NaN", "NaN", "NaN"]  # some writers write NaN instead of empty cells
    lines[6] = "\t".join(cells)
    path.write_text("\n".join(lines) + "\n")
    assert np.isnan(read_recording(path).positions(["el_in"])[0]).all()


# ---------------------------------------------------------------------------------------------
# Format detection
# ---------------------------------------------------------------------------------------------


def test_detect_format_by_extension_and_override(tmp_path):
    assert detect_format("a.csv") == "optitrack_csv"
    assert detect_format("B.C3D") == "c3d" and detect_format(Path("x/y.trc")) == "trc"
    assert detect_format("a.csv", "trc") == "trc"
    assert set(FORMATS) == {"optitrack_csv", "c3d", "trc", "vicon_csv"}
    t, positions = trajectory()
    path = tmp_path / "export.txt"
    write_trc(path, t, positions, rate=RATE)
    assert read_recording(path, format="trc").format == "trc"
    with pytest.raises(DataError, match=r"export\.txt.*field 'format'"):
        read_recording(path)


def test_unknown_explicit_format_suggests_closest():
    with pytest.raises(DataError, match="closest match: 'optitrack_csv'") as info:
        detect_format("a.csv", "optitrack", trial="t9")
    assert "trial 't9'" in str(info.value) and "field 'format'" in str(info.value)


# ---------------------------------------------------------------------------------------------
# Bad input: each a DataError naming the file and the field
# ---------------------------------------------------------------------------------------------


def expect_error(path: Path, field: str, *, match: str = "", fmt: str | None = None) -> DataError:
    with pytest.raises(DataError) as info:
        read_recording(path, fmt, trial="s01")
    text = str(info.value)
    assert path.name in text and f"field '{field}'" in text and "trial 's01'" in text, text
    assert match in text, text
    return info.value


@pytest.fixture
def csv_lines(tmp_path) -> list[str]:
    """A valid Motive export as lines (data start at index 7, i.e. file line 8)."""
    t, positions = trajectory()
    write_optitrack_csv(tmp_path / "good.csv", t, positions, rate=RATE)
    return (tmp_path / "good.csv").read_text().splitlines()


@pytest.fixture
def trc_lines(tmp_path) -> list[str]:
    """A valid TRC as lines (data start at index 6, i.e. file line 7)."""
    t, positions = trajectory()
    write_trc(tmp_path / "good.trc", t, positions, rate=RATE)
    return (tmp_path / "good.trc").read_text().splitlines()


def save(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def set_cell(line: str, index: int, value: str, sep: str = ",") -> str:
    cells = line.split(sep)
    cells[index] = value
    return sep.join(cells)


def test_missing_empty_and_unknown(tmp_path):
    expect_error(tmp_path / "nothere.csv", "path", match="not found")
    (tmp_path / "empty.trc").write_text("")
    expect_error(tmp_path / "empty.trc", "path", match="empty")
    (tmp_path / "blank.csv").write_text("\n \n")
    expect_error(tmp_path / "blank.csv", "path")
    (tmp_path / "data.xyz").write_text("1,2,3\n")
    expect_error(tmp_path / "data.xyz", "format", match=".xyz")


def test_not_motive_and_wrong_delimiter(tmp_path, csv_lines):
    expect_error(
        save(tmp_path / "semi.csv", [line.replace(",", ";") for line in csv_lines]),
        "delimiter",
        match="semicolon",
    )
    expect_error(
        save(tmp_path / "other.csv", ["a,b,c", "1,2,3"]),
        "Format Version",
        match="not an OptiTrack Motive CSV export",
    )
    expect_error(save(tmp_path / "cut_header.csv", csv_lines[:5]), "Frame", match="no 'Frame")
    (tmp_path / "binary.csv").write_bytes(b"\x00\x01\x02garbage")
    expect_error(tmp_path / "binary.csv", "format", match="binary")


def test_row_cut_mid_way(tmp_path, csv_lines, trc_lines):
    cut = csv_lines[:20] + [csv_lines[20][: len(csv_lines[20]) // 2]]
    expect_error(save(tmp_path / "cut.csv", cut), "Frame", match="line 21 (Frame 13)")
    cut = trc_lines[:20] + [trc_lines[20][:30]]
    expect_error(save(tmp_path / "cut.trc", cut), "Frame#", match="line 21 (Frame# 15)")


def test_text_in_numeric_column(tmp_path, csv_lines, trc_lines):
    csv_lines[9] = set_cell(csv_lines[9], 2 + 3 * 2 + 1, "12,5".replace(",", "x"))
    error = expect_error(save(tmp_path / "text.csv", csv_lines), "el_tip", match="line 10")
    assert "'el_tip Y'" in str(error) and "'12x5'" in str(error)
    trc_lines[8] = set_cell(trc_lines[8], 1, "0.02s", "\t")
    expect_error(save(tmp_path / "text.trc", trc_lines), "Time", match="line 9")
    csv_lines[20] = set_cell(csv_lines[20], 1, "abc")
    expect_error(save(tmp_path / "time.csv", csv_lines), "Time (Seconds)", match="line 21")


@pytest.mark.parametrize("text", ["inf", "-inf", "nan", "NaN"])
def test_non_finite_text_outside_gaps(tmp_path, csv_lines, text):
    csv_lines[8] = set_cell(csv_lines[8], 2, text)
    expect_error(save(tmp_path / "nonfinite.csv", csv_lines), "el_in", match="non-finite")


def test_incomplete_sample_and_trc_inf(tmp_path, csv_lines, trc_lines):
    csv_lines[8] = set_cell(csv_lines[8], 3, "")
    expect_error(save(tmp_path / "partial.csv", csv_lines), "el_in", match="only some of X, Y, Z")
    trc_lines[7] = set_cell(trc_lines[7], 5, "inf", "\t")
    expect_error(save(tmp_path / "inf.trc", trc_lines), "el_out", match="line 8")


def test_duplicated_and_decreasing_times(tmp_path, csv_lines, trc_lines):
    csv_lines[12] = set_cell(csv_lines[12], 1, csv_lines[11].split(",")[1])
    expect_error(
        save(tmp_path / "dup.csv", csv_lines),
        "Time (Seconds)",
        match="duplicated time stamps at frames 4 and 5 (lines 12 and 13)",
    )
    trc_lines[10] = set_cell(trc_lines[10], 1, "0.001", "\t")
    expect_error(save(tmp_path / "back.trc", trc_lines), "Time", match="frames 3 and 4")


def test_rate_disagrees_with_time_column(tmp_path):
    t, positions = trajectory()
    write_optitrack_csv(tmp_path / "rate.csv", t * 1.05, positions, rate=RATE)
    expect_error(tmp_path / "rate.csv", "Export Frame Rate", match="100 Hz")
    write_trc(tmp_path / "rate.trc", t, positions, rate=120.0)
    expect_error(tmp_path / "rate.trc", "DataRate", match="120 Hz")
    write_optitrack_csv(tmp_path / "ok.csv", t * 1.005, positions, rate=RATE)  # within 1 %
    assert read_recording(tmp_path / "ok.csv").rate == RATE


def test_units_missing_or_not_a_length(tmp_path, csv_lines, trc_lines):
    header = csv_lines[0].split(",")
    i = header.index("Length Units")
    without = ",".join(header[:i] + header[i + 2 :])
    expect_error(
        save(tmp_path / "nounits.csv", [without, *csv_lines[1:]]), "Length Units", match="no 'Length Units'"
    )
    header[i + 1] = "Pixels"
    expect_error(
        save(tmp_path / "pixels.csv", [",".join(header), *csv_lines[1:]]),
        "Length Units",
        match="not a length",
    )
    trc_lines[2] = set_cell(trc_lines[2], 4, "deg", "\t")
    expect_error(save(tmp_path / "deg.trc", trc_lines), "Units", match="'deg'")
    trc_lines[2] = set_cell(trc_lines[2], 4, "", "\t")
    expect_error(save(tmp_path / "nounits.trc", trc_lines), "Units")


def test_trc_header_checks(tmp_path, trc_lines):
    expect_error(save(tmp_path / "a.trc", trc_lines[:-5]), "NumFrames", match="55 data rows")
    expect_error(save(tmp_path / "b.trc", ["Frame#\tTime", *trc_lines[1:]]), "PathFileType")
    expect_error(
        save(tmp_path / "c.trc", [trc_lines[0], trc_lines[1].replace("\t", ","), *trc_lines[2:]]),
        "DataRate",
        match="comma",
    )


def test_truncated_and_invalid_c3d(tmp_path):
    t, positions = trajectory()
    for integer in (False, True):
        path = tmp_path / "full.c3d"
        write_c3d(path, t, positions, rate=RATE, integer=integer)
        raw = path.read_bytes()
        data_start = (struct.unpack_from("<H", raw, 16)[0] - 1) * 512
        (tmp_path / "cut.c3d").write_bytes(raw[: data_start + 700])
        expect_error(tmp_path / "cut.c3d", "POINT:FRAMES", match="truncated")
        (tmp_path / "cut2.c3d").write_bytes(raw[:600])
        expect_error(tmp_path / "cut2.c3d", "C3D header", match="truncated")
    (tmp_path / "text.c3d").write_text("not a c3d file\n" * 50)
    expect_error(tmp_path / "text.c3d", "C3D header", match="not a C3D file")


def test_unknown_label_names_closest_match(tmp_path):
    t, positions = trajectory()
    write_trc(tmp_path / "a.trc", t, positions, rate=RATE)
    recording = read_recording(tmp_path / "a.trc", trial="s02")
    with pytest.raises(DataError) as info:
        recording.positions(["el_in", "wr_thumb"])
    text = str(info.value)
    assert "field 'wr_thumb'" in text and "closest match: 'wr_th'" in text
    assert "a.trc" in text and "trial 's02'" in text and "el_tip" in text
    assert recording.positions("hand").shape == (N_FRAMES, 1, 3)


# ---------------------------------------------------------------------------------------------
# Damage found by the property-based test (tests/test_input_fuzz.py), each fixed at its root
# ---------------------------------------------------------------------------------------------


def c3d_record(raw: bytes, group: str, name: str) -> int:
    """Byte offset of the record GROUP:NAME (its name-length byte) in an ezc3d-written C3D."""
    start = (raw[0] - 1) * 512 + 4
    position, groups = start, {}
    while True:
        n_chars, record_id = struct.unpack_from("<bb", raw, position)
        label = raw[position + 2 : position + 2 + abs(n_chars)].decode()
        if record_id < 0:
            groups[-record_id] = label
        elif groups.get(record_id) == group and label == name:
            return position
        link = struct.unpack_from("<h", raw, position + 2 + abs(n_chars))[0]
        position = position + 2 + abs(n_chars) + link


@pytest.fixture
def analog_c3d(tmp_path) -> bytes:
    t, positions = trajectory()
    analog = np.column_stack([np.sin(np.arange(N_FRAMES * 10) / 7.0)] * 2)
    write_c3d(tmp_path / "analog.c3d", t, positions, rate=RATE, analog=analog, analog_rate=1000.0)
    return (tmp_path / "analog.c3d").read_bytes()


def test_c3d_damaged_parameter_section_is_refused_before_ezc3d(tmp_path, analog_c3d):
    """ezc3d 1.7 crashes the interpreter (segmentation fault) on the first two, silently returns
    wrong data for a data block that starts inside the parameters and for a wrong ANALOG:USED,
    and refuses the rest with an OSError that names no field."""

    def damaged(name: str, offset: int, value: int) -> Path:
        raw = bytearray(analog_c3d)
        raw[offset] = value
        (tmp_path / name).write_bytes(bytes(raw))
        return tmp_path / name

    scale = c3d_record(analog_c3d, "ANALOG", "SCALE")
    # the channel scales renamed (SCALE -> SxALE) or moved to another group: no scale per channel
    expect_error(damaged("renamed.c3d", scale + 3, ord("x")), "ANALOG:SCALE", match="2 analog")
    expect_error(damaged("moved.c3d", scale + 1, 87), "ANALOG:SCALE", match="0 values")
    # a parameter's type byte and its link to the next record
    kind = scale + 2 + 5 + 2
    expect_error(damaged("type.c3d", kind, 9), "ANALOG:SCALE", match="type 9")
    expect_error(damaged("link.c3d", scale + 2 + 5 + 1, 0x7F), "ANALOG:SCALE", match="outside")
    expect_error(damaged("processor.c3d", (analog_c3d[0] - 1) * 512 + 3, 86), "C3D parameters", match="MIPS")
    expect_error(
        damaged("data_start.c3d", 16, analog_c3d[0]), "C3D header", match="not after the parameter section"
    )
    expect_error(damaged("key.c3d", 1, 0x51), "C3D header", match="not a C3D file")
    used = c3d_record(analog_c3d, "ANALOG", "USED")
    expect_error(damaged("used.c3d", used + 2 + 4 + 2 + 2, 3), "ANALOG:USED", match="disagree on ANALOG:USED")


def test_c3d_non_finite_and_huge_coordinates(tmp_path):
    t, positions = trajectory()
    positions["wr_th"][7] = [0.3, 1e9, 0.2]  # a damaged sample, 1e6 km away
    write_c3d(tmp_path / "huge.c3d", t, positions, rate=RATE)
    expect_error(tmp_path / "huge.c3d", "wr_th", match="frame 7")
    raw = bytearray((tmp_path / "huge.c3d").read_bytes())
    data_start = (struct.unpack_from("<H", raw, 16)[0] - 1) * 512
    # frame 0, point 3 (el_tip), X: float32 inf; its residual word stays 0 (valid)
    struct.pack_into("<f", raw, data_start + 4 * (4 * 2), np.inf)
    (tmp_path / "inf.c3d").write_bytes(bytes(raw))
    expect_error(tmp_path / "inf.c3d", "el_tip", match="non-finite coordinate at frame 0")


def test_huge_numbers_and_python_only_number_spellings_are_refused(tmp_path, csv_lines, trc_lines):
    lines = list(csv_lines)
    lines[9] = set_cell(lines[9], 2 + 3 * 4, "1e300")  # wr_pi X, line 10
    expect_error(save(tmp_path / "huge.csv", lines), "wr_pi", match="line 10")
    lines = list(csv_lines)
    lines[30] = set_cell(lines[30], 1, "1e300")
    expect_error(save(tmp_path / "time.csv", lines), "Time (Seconds)", match="line 31")
    # Python's float() reads '1_000' and full-width digits; no export writes them
    for text in ("1_000", "\uff11\uff12"):
        lines = list(csv_lines)
        lines[12] = set_cell(lines[12], 2 + 3 * 5 + 2, text)
        expect_error(save(tmp_path / "spelling.csv", lines), "hand", match="is not a number")


@pytest.mark.parametrize("count", ["1e400", "59.5", "-3", "many"])
def test_trc_counts_must_be_whole_numbers(tmp_path, trc_lines, count):
    trc_lines[2] = set_cell(trc_lines[2], 2, count, "\t")
    expect_error(save(tmp_path / "count.trc", trc_lines), "NumFrames", match="whole number")


@pytest.mark.parametrize("version", ["1.1", "1.3", "2.0", ""])
def test_motive_header_of_another_format_version(tmp_path, csv_lines, version):
    csv_lines[0] = set_cell(csv_lines[0], 1, version)
    error = expect_error(
        save(tmp_path / "version.csv", csv_lines), "Format Version", match=f"Format Version '{version}'"
    )
    assert "1.2x" in str(error)


# ---------------------------------------------------------------------------------------------
# Files as labs write them
# ---------------------------------------------------------------------------------------------


def test_motive_3_parent_row_is_read(tmp_path, csv_lines):
    """Motive 3 can add a 'Parent' description row below 'ID'."""
    t, positions = trajectory()
    width = len(csv_lines[2].split(","))
    parent = ",Parent," + ",".join(["Skeleton"] * (width - 2))
    save(tmp_path / "motive3.csv", [*csv_lines[:5], parent, *csv_lines[5:]])
    check_round_trip(read_recording(tmp_path / "motive3.csv"), t, positions, TEXT_TOL)


def test_trc_as_opensim_writes_it(tmp_path):
    """OpenSim's TRCFileAdapter: full path in line 1, OrigDataStartFrame 0, trailing tabs on
    every line, 17 significant digits, 'nan' for occluded samples."""
    t, positions = trajectory()
    path = tmp_path / "opensim.trc"
    write_trc(path, t, positions, units="m", rate=RATE, style="opensim")
    text = path.read_text()
    assert "\tnan\tnan\tnan\t" in text and text.splitlines()[3].endswith("hand\t\t\t")
    recording = read_recording(path)
    assert recording.meta["orig_data_start_frame"] == "0"
    check_round_trip(recording, t, positions, 1e-12)  # 17 digits: exact to round-off


def test_c3d_with_more_than_255_points_uses_labels2(tmp_path):
    """Vicon and ezc3d split POINT:LABELS beyond 255 points into POINT:LABELS2."""
    t = np.arange(5) / RATE
    positions = {f"M{i:03d}": np.full((5, 3), 0.001 * i) for i in range(300)}
    write_c3d(tmp_path / "many.c3d", t, positions, rate=RATE, integer=True)
    recording = read_recording(tmp_path / "many.c3d")
    assert recording.labels == tuple(positions)
    np.testing.assert_allclose(recording.positions(["M299"])[:, 0], 0.299, atol=1e-5)


@pytest.mark.parametrize("devices", [False, True])
@pytest.mark.parametrize("units", ["mm", "m"])
def test_vicon_nexus_csv_round_trip(tmp_path, devices, units):
    t, positions = trajectory()
    path = tmp_path / "nexus.csv"
    write_vicon_csv(
        path, t + 0.4, positions, units=units, rate=RATE, subject="ADL001", first_frame=41, devices=devices
    )
    recording = read_recording(path, "vicon_csv", trial="v1")
    assert recording.format == "vicon_csv" and recording.source_units == units
    assert recording.labels == tuple(f"ADL001:{label}" for label in LABELS)
    assert recording.meta["subjects"] == ["ADL001"] and recording.meta["first_file_frame"] == 41
    np.testing.assert_allclose(recording.times(), t + 0.4, atol=1e-12)  # (Frame - 1) / rate
    got = recording.positions([f"ADL001:{label}" for label in LABELS])
    want = stacked(positions)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.nanmax(np.abs(got - want)) <= TEXT_TOL
    # the configured label without the subject prefix names the same marker
    np.testing.assert_array_equal(recording.positions(["el_in"]), got[:, :1])


def test_vicon_nexus_csv_bad_input(tmp_path):
    t, positions = trajectory()
    path = tmp_path / "nexus.csv"
    write_vicon_csv(path, t, positions, rate=RATE)
    lines = path.read_text().splitlines()
    expect_error(path, "Format Version", match="set the trial's format to vicon_csv")
    expect_error(
        save(tmp_path / "no_units.csv", [*lines[:4], ",," + "," * 17, *lines[5:]]),
        "units",
        match="never guesses units",
        fmt="vicon_csv",
    )
    deg = lines[4].split(",")
    deg[2:5] = ["deg"] * 3
    expect_error(
        save(tmp_path / "deg.csv", [*lines[:4], ",".join(deg), *lines[5:]]),
        "units",
        match="not a length",
        fmt="vicon_csv",
    )
    mixed = lines[4].split(",")
    mixed[5] = "m"  # the second marker's X in metres, the rest in millimetres
    error = expect_error(
        save(tmp_path / "mixed.csv", [*lines[:4], ",".join(mixed), *lines[5:]]),
        "units (Subject:el_out X)",
        match="gives 'mm' under the first coordinate but 'm' under Subject:el_out X (column 6)",
        fmt="vicon_csv",
    )
    assert "line 5" in str(error)
    expect_error(
        save(tmp_path / "devices.csv", ["Devices", *lines[1:]]),
        "Trajectories",
        match="sections found: Devices",
        fmt="vicon_csv",
    )
    expect_error(
        save(tmp_path / "cut.csv", [*lines[:20], lines[20][:25]]), "Frame", match="line 21", fmt="vicon_csv"
    )
    dup = [*lines[:10], lines[9], *lines[10:]]
    expect_error(save(tmp_path / "dup.csv", dup), "Frame", match="duplicated time stamps", fmt="vicon_csv")
    sub = list(lines)
    sub[8] = set_cell(sub[8], 1, "1")
    expect_error(save(tmp_path / "sub.csv", sub), "Sub Frame", match="line 9", fmt="vicon_csv")
    text = list(lines)
    text[8] = set_cell(text[8], 5, "12,5".replace(",", ";"))
    expect_error(save(tmp_path / "text.csv", text), "Subject:el_out", match="'12;5'", fmt="vicon_csv")
    write_optitrack_csv(tmp_path / "motive.csv", t, positions, rate=RATE)
    expect_error(tmp_path / "motive.csv", "format", match="Motive CSV export, not a Vicon", fmt="vicon_csv")


@pytest.mark.parametrize(
    ("compress", "words"),
    [
        (lambda raw: gzip.compress(raw, mtime=0), "a gzip archive: decompress it first"),
        (lambda raw: bz2.compress(raw), "a bzip2 archive"),
        (lambda raw: lzma.compress(raw), "an xz archive"),
    ],
)
def test_a_compressed_c3d_under_a_c3d_name_says_what_it_is(tmp_path, compress, words):
    raw = c3d_of_trajectory(tmp_path, "good.c3d")
    (tmp_path / "packed.c3d").write_bytes(compress(raw))
    expect_error(tmp_path / "packed.c3d", "C3D header", match=f"not a C3D file: the file is {words}")


def test_a_zipped_c3d_under_a_c3d_name_says_what_it_is(tmp_path):
    import zipfile

    raw = c3d_of_trajectory(tmp_path, "good.c3d")
    with zipfile.ZipFile(tmp_path / "packed.c3d", "w") as z:
        z.writestr("good.c3d", raw)
    expect_error(tmp_path / "packed.c3d", "C3D header", match="the file is a ZIP archive")


def test_two_subjects_in_one_vicon_file_make_a_label_ambiguous(tmp_path):
    t, positions = trajectory()
    path = tmp_path / "two.csv"
    write_vicon_csv(
        path,
        t,
        {
            **{f"SubjA:{k}": v for k, v in positions.items()},
            **{f"SubjB:{k}": v + 1.0 for k, v in positions.items()},
        },
        rate=RATE,
        subject=None,
    )
    recording = read_recording(path, "vicon_csv", trial="v2")
    assert recording.meta["subjects"] == ["SubjA", "SubjB"]
    with pytest.raises(DataError) as info:
        recording.positions(["el_tip"])
    text = str(info.value)
    assert "trial 'v2'" in text and "two.csv" in text and "field 'el_tip'" in text
    assert "'SubjA:el_tip' and 'SubjB:el_tip'" in text and "ambiguous" in text
    np.testing.assert_allclose(
        recording.positions(["SubjB:el_tip"])[:, 0], positions["el_tip"] + 1.0, atol=TEXT_TOL
    )


def test_command_line_lists_labels_units_rate_and_gaps(tmp_path, capsys):
    t, positions = trajectory()
    write_c3d(tmp_path / "lab.c3d", t, positions, units="mm", rate=RATE)
    assert main([str(tmp_path / "lab.c3d")]) == 0
    out = capsys.readouterr().out
    assert "format: c3d (armocap)" in out and "units: mm" in out
    assert f"rate: 100 Hz, {N_FRAMES} frames, 0.590 s" in out
    # el_out misses frames 10-13, hand 55-59 (its last sample present is at 0.54 s)
    assert "el_out       4 missing     0.000    0.590" in out
    assert "hand         5 missing     0.000    0.540" in out
    # the median position (m, 3 decimals), e.g. to tell the vertical axis
    hand = positions["hand"][~np.isnan(positions["hand"]).any(axis=1)]
    assert " ".join(f"{v:7.3f}" for v in np.median(hand, axis=0)) in out
    lines = describe(read_recording(tmp_path / "lab.c3d"))
    assert len(lines) == 5 + len(LABELS)
    (tmp_path / "bad.trc").write_text("nothing\n")
    assert main([str(tmp_path / "bad.trc")]) == 1
    assert "field 'PathFileType'" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# Motive rigid bodies: the fit and the quaternion written
# ---------------------------------------------------------------------------------------------


def motive_columns(path: Path) -> dict[tuple[str, str, str, str], np.ndarray]:
    """(type, name, component, axis) -> the column's values of a Motive CSV (NaN for empty cells)."""
    lines = path.read_text().splitlines()
    header = [line.split(",") for line in lines[2:7]]
    rows = np.array([[float(c) if c else np.nan for c in line.split(",")] for line in lines[7:]])
    return {
        (header[0][j], header[1][j], header[3][j], header[4][j]): rows[:, j] for j in range(2, rows.shape[1])
    }


def tilted_turn(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A rotation about a fixed tilted axis by 0 .. 1.9 pi: axis (3,), angles (n,) rad, and the
    expected quaternions (n, 4) x, y, z, w with w >= 0, from the axis-angle formula."""
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    angle = np.linspace(0.0, 1.9 * np.pi, n)
    q = np.column_stack([np.sin(angle / 2)[:, None] * axis, np.cos(angle / 2)])
    return axis, angle, q * np.sign(q[:, 3:4])  # the angles avoid w = 0 (pi)


def rotate(axis: np.ndarray, angle: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: points (k, 3) turned by each angle (n,) about axis -> (n, k, 3)."""
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    return c * points + s * np.cross(axis, points) + (1 - c) * (points @ axis)[:, None] * axis


@pytest.mark.parametrize("units", ["mm", "m"])
def test_motive_rigid_body_quaternion_and_solved_markers_of_a_3d_turn(tmp_path, units):
    """Noise-free markers of a body turned about a tilted axis through more than pi, with one
    marker hidden in some frames: the file's quaternion is the body-to-world rotation, scalar
    last with W >= 0, to the 6 printed decimals (1e-6); the pivot and the solved markers are the
    true ones to the printed decimals of the unit (1e-6 of the unit, plus float round-off)."""
    n = 41
    t = np.arange(n) / RATE
    local = np.array([[0.06, 0.0, 0.01], [-0.02, 0.05, 0.0], [0.0, -0.03, 0.04], [-0.04, -0.02, -0.05]])
    local -= local.mean(axis=0)
    axis, angle, expected_q = tilted_turn(n)
    pivot = np.column_stack([0.3 + 0.2 * t, 1.1 - 0.1 * t, 0.2 * t**2])
    points = rotate(axis, angle, local) + pivot[:, None]
    names = [f"Hand:Marker{i + 1}" for i in range(len(local))]
    markers = {name: points[:, i].copy() for i, name in enumerate(names)}
    markers[names[2]][15:25] = np.nan
    path = tmp_path / "turn.csv"
    write_optitrack_csv(path, t, markers, units=units, rate=RATE, rigid_bodies={"Hand": names})
    columns = motive_columns(path)
    scale = LENGTH_UNITS[units]  # metres per file unit
    tol = 1e-6 * scale + 1e-12
    quaternion = np.column_stack([columns["Rigid Body", "Hand", "Rotation", a] for a in "XYZW"])
    np.testing.assert_allclose(quaternion, expected_q, atol=1e-6)
    assert (quaternion[:, 3] >= 0).all()
    written_pivot = np.column_stack([columns["Rigid Body", "Hand", "Position", a] for a in "XYZ"])
    np.testing.assert_allclose(written_pivot * scale, pivot, atol=tol)
    assert np.abs(columns["Rigid Body", "Hand", "Mean Marker Error", ""]).max() <= 1e-6
    for i, name in enumerate(names):
        solved = np.column_stack([columns["Rigid Body Marker", name, "Position", a] for a in "XYZ"])
        np.testing.assert_allclose(solved * scale, points[:, i], atol=tol)  # hidden ones too
        quality = columns["Rigid Body Marker", name, "Marker Quality", ""]
        np.testing.assert_array_equal(quality, np.isfinite(markers[name]).all(axis=1).astype(float))
    recording = read_recording(path)
    np.testing.assert_allclose(recording.positions(["Hand"])[:, 0], pivot, atol=tol)
    got = recording.positions(names)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(np.stack([markers[m] for m in names], axis=1)))
    np.testing.assert_allclose(got[~np.isnan(got)], points[~np.isnan(got)], atol=tol)


def test_motive_rigid_body_fit_of_noisy_markers_is_rigid_and_least_squares(tmp_path):
    """Markers with 1 mm noise: the solved markers keep the body's shape (the measured markers
    of the first frame: their distances to 1e-5 mm) and fit the measured ones better (sum of
    squared distances) than that shape moved by the true motion and than the fitted pose turned
    by 2 mrad or shifted by 0.1 mm (1e-10 m^2 slack for the 6 printed decimals)."""
    n = 30
    t = np.arange(n) / RATE
    local = np.array([[0.07, 0.0, 0.0], [0.0, 0.06, 0.0], [0.0, 0.0, 0.05], [-0.04, -0.03, -0.02]])
    local -= local.mean(axis=0)
    axis, angle, _ = tilted_turn(n)
    pivot = np.column_stack([0.5 * t, np.ones(n), -0.2 * t])
    rng = np.random.default_rng(3)
    measured = rotate(axis, angle, local) + pivot[:, None] + rng.normal(scale=1e-3, size=(n, 4, 3))
    names = [f"Arm:Marker{i + 1}" for i in range(len(local))]
    path = tmp_path / "noisy.csv"
    markers = {m: measured[:, i] for i, m in enumerate(names)}
    write_optitrack_csv(path, t, markers, units="mm", rate=RATE, rigid_bodies={"Arm": names})
    columns = motive_columns(path)
    solved = 1e-3 * np.stack(
        [np.column_stack([columns["Rigid Body Marker", m, "Position", a] for a in "XYZ"]) for m in names],
        axis=1,
    )

    def distances(x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(x[:, :, None] - x[:, None, :], axis=-1)

    shape = measured[0] - measured[0].mean(axis=0)
    np.testing.assert_allclose(
        distances(solved), np.broadcast_to(distances(shape[None]), (n, 4, 4)), atol=1e-8
    )

    def misfit(x: np.ndarray) -> np.ndarray:
        return ((x - measured) ** 2).sum(axis=(1, 2))

    fitted = misfit(solved)
    centre = solved.mean(axis=1, keepdims=True)
    rivals = [rotate(axis, angle, shape) + measured.mean(axis=1, keepdims=True)]
    for _ in range(6):
        turn = rng.normal(size=3)
        turned = rotate(turn / np.linalg.norm(turn), np.array([2e-3]), (solved - centre).reshape(-1, 3))
        rivals.append(turned[0].reshape(n, 4, 3) + centre)
        shift = rng.normal(size=3)
        rivals.append(solved + 1e-4 * shift / np.linalg.norm(shift))
    for rival in rivals:
        assert (fitted <= misfit(rival) + 1e-10).all()
    error = 1e-3 * columns["Rigid Body", "Arm", "Mean Marker Error", ""]
    np.testing.assert_allclose(error, np.linalg.norm(solved - measured, axis=2).mean(axis=1), atol=1e-8)


# ---------------------------------------------------------------------------------------------
# C3D and TRC as other tools write them (issue 17): each layout written here, never copied
# ---------------------------------------------------------------------------------------------


def c3d_of_trajectory(tmp_path: Path, name: str, *, integer: bool = False, **kw) -> bytes:
    t, positions = trajectory()
    write_c3d(tmp_path / name, t, positions, rate=RATE, integer=integer, **kw)
    return (tmp_path / name).read_bytes()


@pytest.mark.parametrize("integer", [False, True])
def test_c3d_header_that_disagrees_with_the_parameter_section_reads_by_the_parameters(tmp_path, integer):
    """The header's frame range, rate, point count and scale differ from POINT:FRAMES, RATE, USED
    and SCALE; the data block holds the parameter section's 60 frames exactly and cannot hold
    the header's 1149: read by the parameter section, every disagreement noted."""
    raw = c3d_of_trajectory(tmp_path, "good.c3d", integer=integer)
    scale = struct.unpack_from("<f", raw, 12)[0]
    path = tmp_path / "header.c3d"
    path.write_bytes(u.header_words(raw, first=1, last=1149, rate=50.0, n_points=7, scale=2 * scale))
    recording = read_recording(path)
    t, positions = trajectory()
    tol = 0.5 * scale * 1e-3 * 1.001 if integer else FLOAT_C3D_TOL  # POINT:SCALE's round-off, mm
    check_round_trip(recording, t, positions, tol)
    notes = "\n".join(recording.meta["notes"])
    assert "the header's frame range 1-1149 (1149 frames) disagrees with POINT:FRAMES = 60" in notes
    assert "the header's rate 50 Hz disagrees with POINT:RATE 100 Hz" in notes
    assert "the header announces 7 points, POINT:USED 6" in notes
    assert f"the header's scale {2 * scale:g}" in notes and f"POINT:SCALE {scale:g}" in notes
    assert len(recording.meta["notes"]) == 4
    (rate_warning,) = recording.meta["warnings"]  # the rate times every sample: a warning
    assert rate_warning.startswith("the header's rate 50 Hz disagrees with POINT:RATE 100 Hz: read at 100 Hz")
    assert (
        "the recording runs 0-0.590 s (60 frames), where the header's rate would give 1.180 s" in rate_warning
    )
    assert all(
        n.endswith("read by the parameter section, as the C3D format prescribes")
        for n in recording.meta["notes"]
        if n != rate_warning
    )
    assert any(line.startswith("note: the header's frame range 1-1149") for line in describe(recording))


def test_c3d_data_that_end_after_whole_frames_short_of_the_count_are_read_with_a_warning(tmp_path, capsys):
    """Optotrak's export: POINT:FRAMES and the header announce 1149 frames, the data block ends
    exactly after 29 whole frames (no partial frame, no padding to a block): those are read,
    with a note that is also a warning, saying both counts and that a copy cut at a frame
    boundary would look the same. Cut on a 512-byte block, or inside a frame, the same file is
    truncated."""
    raw = c3d_of_trajectory(tmp_path, "good.c3d")
    start = u.data_start(raw)
    frame = 4 * 4 * len(LABELS)  # float storage: X, Y, Z and a residual word per point
    counted = u.header_words(u.set_parameter(raw, "POINT", "FRAMES", 1149), last=1149)
    (tmp_path / "stopped.c3d").write_bytes(counted[: start + 29 * frame])
    recording = read_recording(tmp_path / "stopped.c3d")
    _, positions = trajectory()
    assert recording.n_frames == 29 and recording.rate == RATE
    got, want = recording.positions(LABELS), stacked(positions)[:29]
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    assert np.nanmax(np.abs(got - want)) <= FLOAT_C3D_TOL
    (note,) = recording.meta["notes"]
    assert recording.meta["warnings"] == [note]
    assert note.startswith(
        "POINT:FRAMES announces 1149 frames (as does the header's frame range) but the data block holds 29,"
    )
    assert "29 frames are read" in note
    assert "A copy truncated exactly at a frame boundary would look the same" in note
    assert "if the recording had the 1149 frames announced, the last 1120 are missing" in note
    assert f"warning: {note}" in describe(recording) and f"note: {note}" not in describe(recording)
    assert main([str(tmp_path / "stopped.c3d")]) == 0
    assert f"\nwarning: {note}\n" in capsys.readouterr().out
    assert (32 * frame) % 512 == 0  # 32 frames end on a block: a copy cut there is not told apart
    (tmp_path / "block.c3d").write_bytes(counted[: start + 32 * frame])
    expect_error(tmp_path / "block.c3d", "POINT:FRAMES", match="holds only 32; the file is truncated")
    (tmp_path / "cut.c3d").write_bytes(counted[: start + 29 * frame + 5])
    expect_error(tmp_path / "cut.c3d", "POINT:FRAMES", match="holds only 29; the file is truncated")


def test_c3d_data_block_that_contradicts_the_parameter_section_is_refused_naming_the_fields(tmp_path):
    raw = c3d_of_trajectory(tmp_path, "good.c3d")
    (tmp_path / "frames.c3d").write_bytes(u.set_parameter(raw, "POINT", "FRAMES", 30))
    error = expect_error(tmp_path / "frames.c3d", "POINT:FRAMES", match="the size of the header's layout")
    assert "60 frames" in str(error) and "30 frames (POINT:FRAMES)" in str(error)
    (tmp_path / "both.c3d").write_bytes(u.header_words(u.set_parameter(raw, "POINT", "FRAMES", 90), last=90))
    expect_error(
        tmp_path / "both.c3d",
        "POINT:FRAMES",
        match="announces 90 frames (POINT:FRAMES) but the data block holds only 64",
    )


def test_c3d_data_block_that_matches_neither_header_nor_parameters_is_refused(tmp_path):
    """POINT:FRAMES 30, the header's frame range 1-45, the data block 60 frames: the data
    confirm neither, so the parameter section is not believed (ezc3d would read 30 frames and
    drop 30 without a word); the same file whose header agrees with POINT:FRAMES reads (the
    two agree, and ezc3d reads what they say)."""
    raw = c3d_of_trajectory(tmp_path, "good.c3d")
    frame = 4 * 4 * len(LABELS)
    assert len(raw) - u.data_start(raw) - N_FRAMES * frame < 512  # 60 frames and the padding
    (tmp_path / "neither.c3d").write_bytes(
        u.header_words(u.set_parameter(raw, "POINT", "FRAMES", 30), last=45)
    )
    error = expect_error(tmp_path / "neither.c3d", "POINT:FRAMES", match="holds neither")
    text = str(error)
    assert "30 frames (POINT:FRAMES)" in text and "45 frames" in text, text
    assert "disagree on POINT:FRAMES" in text and "the file is damaged" in text, text
    (tmp_path / "agreeing.c3d").write_bytes(
        u.header_words(u.set_parameter(raw, "POINT", "FRAMES", 30), last=30)
    )
    recording = read_recording(tmp_path / "agreeing.c3d")
    assert recording.n_frames == 30 and recording.meta["notes"] == []


@pytest.mark.parametrize("integer", [False, True])
@pytest.mark.parametrize("zero", [0.0, -0.0], ids=["0", "-0"])
def test_c3d_point_scale_of_zero_is_refused(tmp_path, integer, zero):
    """ezc3d reads the points as floats where POINT:SCALE < 0 and as integers times POINT:SCALE
    otherwise: a scale of 0, of either sign, makes every coordinate 0."""
    import ezc3d

    raw = c3d_of_trajectory(tmp_path, "good.c3d", integer=integer)
    zeroed = u.set_parameter(raw, "POINT", "SCALE", zero)
    written = struct.unpack_from("<f", zeroed, u.record(raw, "POINT", "SCALE").values)[0]
    assert written == 0 and np.signbit(written) == np.signbit(zero)
    (tmp_path / "zero.c3d").write_bytes(zeroed)
    points = ezc3d.c3d(str(tmp_path / "zero.c3d"))["data"]["points"][:3]
    assert np.all(points == 0)  # what ezc3d would return
    expect_error(tmp_path / "zero.c3d", "POINT:SCALE", match=f"POINT:SCALE is {zero:g}: ")
    error = expect_error(tmp_path / "zero.c3d", "POINT:SCALE", match="every coordinate would be 0")
    assert "damaged" in str(error)


def test_c3d_header_scale_of_minus_zero_stores_analog_samples_as_integers_as_ezc3d_reads_them(tmp_path):
    """ezc3d takes the analog samples' storage from the header's scale, float only where it is
    below 0: -0.0 says integers, which POINT:SCALE -1 (floats) contradicts; the file is refused
    as any whose header and POINT:SCALE store the samples differently."""
    t, positions = trajectory()
    analog = np.sin(np.arange(10 * N_FRAMES)[:, None] / 9.0 + np.arange(2))
    write_c3d(tmp_path / "analog.c3d", t, positions, rate=RATE, analog=analog, analog_rate=10 * RATE)
    raw = (tmp_path / "analog.c3d").read_bytes()
    assert read_recording(tmp_path / "analog.c3d").meta["notes"] == []
    (tmp_path / "minus_zero.c3d").write_bytes(u.header_words(raw, scale=-0.0))
    expect_error(
        tmp_path / "minus_zero.c3d",
        "POINT:SCALE",
        match="the header's scale -0 stores the samples as integers but POINT:SCALE -1 as floats",
    )


def test_c3d_parameter_section_that_ends_on_the_byte_before_the_data_reads(tmp_path):
    """Kistler's export ends its parameter records with a zero name length on the last byte
    before the data: a valid end (ezc3d reads such a file, and writes one here), which the
    pre-check took for a section running into the data. Without that zero byte, it does."""
    raw = u.ending_on_the_last_byte(tmp_path / "last.c3d", n_points=3, n_frames=20)
    assert u.records(raw)[1] == u.data_start(raw) - 1
    recording = read_recording(tmp_path / "last.c3d")
    assert recording.labels == ("P0", "P1", "P2") and recording.n_frames == 20
    assert recording.meta["notes"] == []
    (tmp_path / "open.c3d").write_bytes(u.patched(raw, (u.data_start(raw) - 1, "<B", 5)))
    expect_error(tmp_path / "open.c3d", "C3D parameters", match="without an end record; the file is damaged")


@pytest.mark.parametrize(
    ("holds", "says"),
    [
        (
            {"analog_channels": 4, "plates": 2},
            "it holds 4 analog channels at 1000 Hz and 2 force plates instead",
        ),
        ({"rotations": 21}, "it holds 21 rotations (segment poses, the ROTATION group) at 85 Hz instead"),
        ({}, "it holds no analog channels, force plates or rotations either"),
    ],
)
def test_c3d_without_3d_points_is_refused_as_such_not_as_damaged(tmp_path, holds, says):
    """Force plates only (Kistler), rotations only (Theia), nothing: POINT:USED = 0. The first
    file also ends its parameter records on the byte before the data, as Kistler's does."""
    rotations = holds.pop("rotations", 0)
    writer = u.ending_on_the_last_byte if holds else u.ezc3d_file
    raw = writer(tmp_path / "base.c3d", rate=85.0 if rotations else 100.0, **holds)
    if rotations:
        import ezc3d

        c3d = ezc3d.c3d(str(tmp_path / "base.c3d"))
        c3d.add_parameter("ROTATION", "RATE", [85.0])
        c3d.write(str(tmp_path / "base.c3d"))
        raw = (tmp_path / "base.c3d").read_bytes()
    (tmp_path / "none.c3d").write_bytes(u.without_points(raw, rotations=rotations))
    error = expect_error(tmp_path / "none.c3d", "POINT:USED", match="no 3D points (POINT:USED = 0)")
    assert says in str(error) and "damaged" not in str(error)
    assert main([str(tmp_path / "none.c3d")]) == 1


def cleanable_c3d(tmp_path: Path) -> tuple[bytes, object]:
    """A C3D of 91 frames at 100 Hz with the six model markers and three shoulder labels, and
    the trial that cleans it (its file: ``rec.c3d``, written by the caller)."""
    from armocap.config import TrialConfig

    n = 91
    t = np.arange(n) / RATE
    names = ["EIn", "EOut", "ETip", "WTh", "WPi", "Hand", "S1", "S2", "S3"]
    positions = {
        label: np.column_stack(
            [0.1 * (i + 1) + 0.05 * np.sin(3 * t + i), 1.0 + 0.02 * t**2 * i, -0.3 + 0.04 * np.cos(2 * t)]
        )
        for i, label in enumerate(names)
    }
    for k, label in enumerate(names[6:]):
        positions[label] = np.tile([0.2 + 0.03 * (k - 1), 1.2, 0.05 * (k == 2)], (n, 1))
    write_c3d(tmp_path / "rec.c3d", t, positions, rate=RATE)
    raw = (tmp_path / "rec.c3d").read_bytes()
    markers = dict(zip(["el_in", "el_out", "el_tip", "wr_th", "wr_pi", "hand"], names[:6], strict=True))
    trial = TrialConfig(
        name="t1",
        file=tmp_path / "rec.c3d",
        window=(0.2, 0.69),
        markers=markers,
        shoulder=tuple(names[6:]),
        vertical="+y",
        height=1.76,
        mass=75.0,
        hand_offset=(0.0, 0.0, 0.0),
        shoulder_max_motion=0.05,
    )
    return raw, trial


def test_c3d_notes_reach_the_cleaning_summary(tmp_path):
    from armocap.config import CleaningSettings
    from armocap.preprocess.cleaning import clean_trial

    raw, trial = cleanable_c3d(tmp_path)
    (tmp_path / "rec.c3d").write_bytes(u.header_words(raw, last=1149))
    _, report = clean_trial(trial, CleaningSettings.default())
    notes = report.to_dict()["notes"]
    assert any(
        n.startswith(
            "recording: the header's frame range 1-1149 (1149 frames) disagrees with POINT:FRAMES = 91"
        )
        for n in notes
    ), notes


def counted_elsewhere(tmp_path: Path, *, long_frames=None, trial=None, last: int = 60) -> Path:
    """60 frames of 6 points written by ezc3d, with POINT:FRAMES set to 65535 ("Reading the
    frame count": the count is then POINT:LONG_FRAMES, a float, or the TRIAL range, two
    16-bit words each, low word first) and the header's frame range 1-``last``."""
    extra = {}
    if long_frames is not None:
        extra["POINT", "LONG_FRAMES"] = [float(long_frames)]
    if trial is not None:
        extra["TRIAL", "ACTUAL_START_FIELD"] = [trial[0] % 65536, trial[0] // 65536]
        extra["TRIAL", "ACTUAL_END_FIELD"] = [trial[1] % 65536, trial[1] // 65536]
    raw = u.ezc3d_file(tmp_path / "base.c3d", n_points=6, n_frames=60, extra=extra)
    for name in ("ACTUAL_START_FIELD", "ACTUAL_END_FIELD") if trial is not None else ():
        raw = u.retyped(raw, "TRIAL", name, 2)  # integers, as the format stores them
    path = tmp_path / "counted.c3d"
    path.write_bytes(u.header_words(u.set_parameter(raw, "POINT", "FRAMES", -1), last=last))  # 65535
    return path


@pytest.mark.parametrize(
    ("long_frames", "trial"), [(60, None), (None, (1, 60)), (60, (1, 60)), (60, (70001, 70060))]
)
def test_c3d_frame_count_65535_is_read_from_long_frames_or_the_trial_range(tmp_path, long_frames, trial):
    """Where POINT:FRAMES is 65535, POINT:LONG_FRAMES or the TRIAL range (here one starting past
    65535, in two words) gives the count; read as ezc3d reads the file before the change."""
    import ezc3d

    path = counted_elsewhere(tmp_path, long_frames=long_frames, trial=trial)
    want = ezc3d.c3d(str(tmp_path / "base.c3d"))["data"]["points"]
    assert ezc3d.c3d(str(path))["data"]["points"].shape[2] > 60  # ezc3d alone reads the padding too
    recording = read_recording(path)
    assert recording.n_frames == 60 and recording.meta["notes"] == []
    got = recording.positions(list(recording.labels))
    np.testing.assert_allclose(got, want[:3].transpose(2, 1, 0) * 1e-3, rtol=0, atol=1e-12)


def test_c3d_long_frames_and_trial_range_that_disagree_are_refused_naming_both(tmp_path):
    path = counted_elsewhere(tmp_path, long_frames=60, trial=(1, 59))
    error = expect_error(path, "POINT:LONG_FRAMES", match="the two counts that replace it disagree")
    text = str(error)
    assert "POINT:LONG_FRAMES = 60 frames" in text, text
    assert "TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD = 1..59 (59 frames)" in text, text
    path = counted_elsewhere(tmp_path, trial=(60, 1))
    expect_error(path, "TRIAL:ACTUAL_END_FIELD", match="ends at field 1, before it starts (60)")


@pytest.mark.parametrize("source", ["long_frames", "trial"])
def test_c3d_whole_frames_past_the_long_count_are_refused_not_hidden(tmp_path, source):
    """POINT:FRAMES 65535 and a count of 50 where the data block holds 60 frames: ezc3d would
    read all 60 (up to 65535), armocap would keep 50 and hide 10; refused. With the header's
    range 1-60 the header, too, disagrees: refused as a block of the header's layout."""
    import ezc3d

    counts = {"long_frames": 50} if source == "long_frames" else {"trial": (1, 50)}
    field = "POINT:LONG_FRAMES" if source == "long_frames" else "TRIAL:ACTUAL_START_FIELD"
    path = counted_elsewhere(tmp_path, last=50, **counts)
    assert ezc3d.c3d(str(path))["data"]["points"].shape[2] > 60
    past = len(path.read_bytes()) - u.data_start(path.read_bytes()) - 50 * 96  # 10 frames and padding
    assert past >= 512
    error = expect_error(
        path, field, match=f"but the data block runs {past} bytes ({past // 96} whole frames"
    )
    assert "gives 50 frames" in str(error) and "the file is damaged" in str(error)
    path = counted_elsewhere(tmp_path, last=60, **counts)
    expect_error(path, field, match="is the size of the header's layout (60 frames")


def test_c3d_of_65535_frames_reads_and_of_more_is_refused_as_ezc3d_reads_only_65535(tmp_path):
    """ezc3d writes POINT:FRAMES 65535 and the header's range 1-65535 for a take of 65535 frames
    or more; armocap reads it whole, and refuses a longer one (POINT:LONG_FRAMES 70000), of
    which ezc3d returns only the first 65535 frames, rather than read part of it."""
    for n_frames in (65535, 70000):
        raw = u.ezc3d_file(
            tmp_path / f"{n_frames}.c3d",
            n_points=1,
            n_frames=n_frames,
            extra={("POINT", "LONG_FRAMES"): [float(n_frames)]},
        )
        assert struct.unpack_from("<h", raw, u.record(raw, "POINT", "FRAMES").values)[0] == -1
        assert struct.unpack_from("<2H", raw, 6) == (1, 65535)
    recording = read_recording(tmp_path / "65535.c3d")
    assert recording.n_frames == 65535 and recording.meta["notes"] == []
    assert recording.positions(["P0"])[-1, 0, 0] == pytest.approx(1e-3 * (100.0 + 65534))
    error = expect_error(
        tmp_path / "70000.c3d", "POINT:LONG_FRAMES", match="ezc3d reads only the first 65535"
    )
    assert "holds 70000 frames (POINT:LONG_FRAMES)" in str(error) and "damaged" not in str(error)


@pytest.mark.parametrize(("group", "name"), [("POINT", "FRAMES"), ("POINT", "USED"), ("ANALOG", "USED")])
def test_c3d_counts_stored_as_floats_are_refused_naming_the_parameter(tmp_path, group, name):
    """The C3D format stores POINT:FRAMES, POINT:USED and ANALOG:USED as integers; ezc3d fails
    on a float one with a message that names no file ('FRAMES parameter is not an INT'). The
    same value as an int16 in the same place reads."""
    import ezc3d

    raw = u.ezc3d_file(tmp_path / "base.c3d", n_points=6, n_frames=60, analog_channels=2)
    (tmp_path / "float.c3d").write_bytes(u.retyped(raw, group, name, 4))
    with pytest.raises(ValueError, match=f"{name} parameter is not an INT"):
        ezc3d.c3d(str(tmp_path / "float.c3d"))
    expect_error(tmp_path / "float.c3d", f"{group}:{name}", match=f"{group}:{name} is stored as a float")
    (tmp_path / "back.c3d").write_bytes(u.retyped(u.retyped(raw, group, name, 4), group, name, 2))
    assert read_recording(tmp_path / "back.c3d").n_frames == 60


def test_c3d_warning_reaches_the_clean_rules_log_and_the_cleaning_summary(tmp_path):
    """The clean rule (workflow/scripts/clean.py) runs clean_trial inside step_log: a reader's
    warning is a WARNING line of the rule's log (and so on the terminal), and a note in
    cleaning.json; a note that is no warning is not logged as one."""
    from armocap.config import CleaningSettings
    from armocap.pipeline.logs import step_log
    from armocap.preprocess.cleaning import clean_trial

    raw, trial = cleanable_c3d(tmp_path)
    frame = 4 * 4 * 9
    assert (91 * frame) % 512  # the data end exactly after frame 91, off a block
    counted = u.header_words(u.set_parameter(raw, "POINT", "FRAMES", 1149), last=1149)
    (tmp_path / "rec.c3d").write_bytes(counted[: u.data_start(raw) + 91 * frame])
    with step_log(tmp_path / "clean.log", "clean t1"):
        _, report = clean_trial(trial, CleaningSettings.default())
    (warning,) = [line for line in (tmp_path / "clean.log").read_text().splitlines() if " WARNING " in line]
    assert f"trial t1: {tmp_path / 'rec.c3d'}: POINT:FRAMES announces 1149 frames" in warning
    assert "the data block holds 91" in warning and "truncated exactly at a frame boundary" in warning
    assert "the last 1058 are missing" in warning
    assert any(
        n.startswith("recording: POINT:FRAMES announces 1149 frames") for n in report.to_dict()["notes"]
    )
    (tmp_path / "rec.c3d").write_bytes(u.header_words(raw, last=1149))  # a note, not a warning
    with step_log(tmp_path / "clean.log", "clean t1"):
        _, report = clean_trial(trial, CleaningSettings.default())
    assert " WARNING " not in (tmp_path / "clean.log").read_text()
    assert any("disagrees with POINT:FRAMES = 91" in n for n in report.to_dict()["notes"])


def test_a_header_rate_that_disagrees_is_a_warning_and_every_error_after_it_names_it(tmp_path):
    """POINT:RATE 100 Hz, the header's words 11-12 50 Hz: read at 100 Hz (the C3D format's rule,
    ezc3d's too), a WARNING with both numbers in the clean rule's log; a window that then lies
    outside the recording is refused with the warning in the same message."""
    from armocap.config import CleaningSettings
    from armocap.pipeline.logs import step_log
    from armocap.preprocess.cleaning import clean_trial

    raw, trial = cleanable_c3d(tmp_path)
    (tmp_path / "rec.c3d").write_bytes(u.header_words(raw, rate=50.0))
    with step_log(tmp_path / "clean.log", "clean t1"):
        clean, _ = clean_trial(trial, CleaningSettings.default())
    assert len(clean) == 50  # 0.2-0.69 s at 100 Hz
    (warning,) = [line for line in (tmp_path / "clean.log").read_text().splitlines() if " WARNING " in line]
    assert "the header's rate 50 Hz disagrees with POINT:RATE 100 Hz: read at 100 Hz" in warning
    late = dataclasses.replace(trial, window=(0.5, 1.5))  # inside 1.8 s at 50 Hz, not at 100 Hz
    with pytest.raises(DataError) as caught:
        clean_trial(late, CleaningSettings.default())
    message = str(caught.value)
    assert "window 0.5-1.5 s lies outside the recording" in message
    assert "reading rec.c3d warned: the header's rate 50 Hz disagrees with POINT:RATE 100 Hz" in message
    assert message.count("warned") == 1


def test_a_c3d_cut_at_a_frame_boundary_is_called_truncated_where_the_window_then_fails(tmp_path):
    """The data end after 61 of the 91 frames POINT:FRAMES announces: the read succeeds with a
    warning; the window 0.2-0.69 s then lies beyond the 0.6 s read, and that error says the
    file may be truncated, with both counts."""
    from armocap.config import CleaningSettings
    from armocap.preprocess.cleaning import clean_trial

    raw, trial = cleanable_c3d(tmp_path)
    frame = 4 * 4 * 9
    assert (61 * frame) % 512
    (tmp_path / "rec.c3d").write_bytes(raw[: u.data_start(raw) + 61 * frame])
    with pytest.raises(DataError) as caught:
        clean_trial(trial, CleaningSettings.default())
    message = str(caught.value)
    assert message.startswith(f"trial 't1', file '{tmp_path / 'rec.c3d'}'")
    assert "lies outside the recording" in message
    assert "POINT:FRAMES announces 91 frames" in message and "the data block holds 61" in message
    assert "truncated exactly at a frame boundary" in message and "the last 30 are missing" in message


@pytest.mark.parametrize(
    ("changed", "field"), [({"n_points": 7}, "POINT:USED"), ({"n_frames": 61}, "POINT:FRAMES")]
)
def test_c3d_that_ezc3d_reads_otherwise_than_the_check_foresaw_names_the_count_that_differs(
    tmp_path, monkeypatch, changed, field
):
    """Should ezc3d return other counts than the pre-check found (a case it did not foresee:
    here the pre-check's layout is changed), the refusal names POINT:USED where the point count
    differs, else the frame count's field."""
    import dataclasses

    import armocap.io.c3d as reader

    layout = reader._c3d_layout
    monkeypatch.setattr(reader, "_c3d_layout", lambda raw: dataclasses.replace(layout(raw), **changed))
    c3d_of_trajectory(tmp_path, "good.c3d")
    announced = {"n_points": 6, "n_frames": 60, **changed}
    expect_error(
        tmp_path / "good.c3d",
        field,
        match=f"ezc3d read 6 points x 60 frames where the parameter section announces "
        f"{announced['n_points']} (POINT:USED) x {announced['n_frames']} (POINT:FRAMES)",
    )


def test_dec_floats_of_a_c3d_are_read_as_dec_writes_them():
    """DEC (processor 85) stores a float as two 16-bit words, exponent word first, with a bias
    that makes the IEEE reading of the swapped bytes four times the value: 1.0 is 80 40 00 00,
    -0.5 is 00 C0 00 00, 100.0 is C8 43 00 00."""
    from armocap.io.c3d import _c3d_floats

    raw = bytes([0x80, 0x40, 0, 0, 0x00, 0xC0, 0, 0, 0xC8, 0x43, 0, 0])
    np.testing.assert_array_equal(_c3d_floats(raw, 0, 3, dec=True), [1.0, -0.5, 100.0])
    np.testing.assert_array_equal(_c3d_floats(struct.pack("<2f", 1.0, -0.5), 0, 2, dec=False), [1.0, -0.5])


@pytest.mark.parametrize("integer", [False, True])
def test_c3d_in_dec_format_reads_as_the_intel_file_it_was_made_from(tmp_path, integer):
    """A whole DEC (processor 85) file: the Intel file armocap writes, its header's scale and
    rate, float parameters and (float storage) samples rewritten in DEC's format. ezc3d reads
    it as the Intel file, and so does armocap, with the header and parameters decoded alike
    (no disagreement noted)."""
    import ezc3d

    from armocap.io.c3d import _c3d_layout

    t, positions = trajectory()
    analog = np.sin(np.arange(10 * N_FRAMES)[:, None] / 9.0 + np.arange(2))
    write_c3d(
        tmp_path / "intel.c3d", t, positions, rate=RATE, integer=integer, analog=analog, analog_rate=1000.0
    )
    raw = (tmp_path / "intel.c3d").read_bytes()
    dec = u.to_dec(raw)
    assert dec[(dec[0] - 1) * 512 + 3] == 85 and dec[12:16] != raw[12:16]  # the header's scale rewritten
    (tmp_path / "dec.c3d").write_bytes(dec)
    intel, other = ezc3d.c3d(str(tmp_path / "intel.c3d")), ezc3d.c3d(str(tmp_path / "dec.c3d"))
    np.testing.assert_array_equal(other["data"]["points"], intel["data"]["points"])
    np.testing.assert_array_equal(other["data"]["analogs"], intel["data"]["analogs"])
    assert _c3d_layout(dec).processor == "DEC" and _c3d_layout(raw).processor == "Intel"
    want, got = read_recording(tmp_path / "intel.c3d"), read_recording(tmp_path / "dec.c3d")
    assert got.meta["notes"] == [] and got.meta["storage"] == ("integer" if integer else "float")
    assert got.rate == RATE and got.labels == LABELS
    np.testing.assert_array_equal(got.positions(list(LABELS)), want.positions(list(LABELS)))
    np.testing.assert_array_equal(got.meta["analog"], want.meta["analog"])
    tol = 0.5 * struct.unpack_from("<f", raw, 12)[0] * 1e-3 * 1.001 if integer else FLOAT_C3D_TOL
    check_round_trip(got, t, positions, tol)


def trc_with_header(tmp_path: Path, name: str, first: str, values: str, *, crlf: bool = False) -> Path:
    """A TRC written by armocap (41 markers, 238 frames at 100 Hz, mm) with its first line and
    its values line replaced (the names line is the writer's: tab-separated)."""
    n = 238
    t = np.arange(n) / RATE
    positions = {
        f"M{i:02d}": np.column_stack([0.1 * i + 0.01 * np.sin(t), 1.0 + 0.01 * np.cos(t), 0.2 + 0 * t])
        for i in range(41)
    }
    path = tmp_path / name
    write_trc(path, t, positions, rate=RATE)
    lines = path.read_text().split("\n")
    lines[0], lines[2] = first, values
    path.write_bytes(("\r\n" if crlf else "\n").join(lines).encode())
    return path


@pytest.mark.parametrize(
    ("first", "values", "crlf"),
    [
        # older Motion Analysis export (OpenSim's Rajagopal walking data): a first line separated
        # by spaces, values separated by two tabs
        ("PathFileType 4 (X/Y/Z) walk.trc", "100.0\t\t100.0\t\t238\t\t41\t\tmm\t100.0\t1\t238", False),
        ("PathFileType 4 (X/Y/Z) walk.trc", "100.0\t\t100.0\t\t238\t\t41\t\tmm\t100.0\t1\t238", True),
        ("PathFileType\t4\t(X/Y/Z)\twalk.trc", "100.0\t100.0\t238\t41\tmm\t100.0\t1\t238\t", True),
        ("PathFileType  4\t(X/Y/Z) walk.trc", "100.0 100.0  238\t41\tmm\t100.0\t1\t238", False),
    ],
    ids=["double tabs, spaces in line 1", "double tabs, CRLF", "trailing tab, CRLF", "mixed spaces and tabs"],
)
def test_trc_header_values_are_matched_to_their_names(tmp_path, first, values, crlf):
    recording = read_recording(trc_with_header(tmp_path, "walk.trc", first, values, crlf=crlf))
    assert recording.rate == 100.0 and recording.n_frames == 238 and len(recording.labels) == 41
    assert recording.source_units == "mm" and recording.labels[0] == "M00" and recording.labels[-1] == "M40"
    assert recording.meta["header"]["NumFrames"] == "238" and recording.meta["orig_num_frames"] == "238"
    np.testing.assert_allclose(recording.positions(["M40"])[0, 0], [4.0, 1.01, 0.2], atol=TEXT_TOL)


def test_trc_header_whose_names_and_values_cannot_be_matched_names_both_lines(tmp_path):
    path = trc_with_header(
        tmp_path, "short.trc", "PathFileType 4 (X/Y/Z) short.trc", "100.0\t\t100.0\t\t238\t\t41"
    )
    error = expect_error(path, "TRC header", match="cannot be matched")
    text = str(error)
    names = "DataRate<TAB>CameraRate<TAB>NumFrames<TAB>NumMarkers<TAB>Units<TAB>OrigDataRate<TAB>OrigDataStartFrame<TAB>OrigNumFrames"
    assert f"8 names (line 2: '{names}')" in text  # every name shows
    assert "4 values (line 3: '100.0<TAB><TAB>100.0<TAB><TAB>238<TAB><TAB>41')" in text


def test_trc_header_with_more_values_than_names_is_refused_as_opensim_refuses_it(tmp_path):
    """OpenSim's TRC reader refuses a values line whose count differs from the names' (after
    dropping empty cells): which value is the extra one, the file does not say."""
    values = "100.0\t100.0\t238\t41\tmm\t100.0\t1\t238\t7"
    path = trc_with_header(tmp_path, "more.trc", "PathFileType\t4\t(X/Y/Z)\tmore.trc", values)
    error = expect_error(path, "TRC header", match="8 names (line 2: 'DataRate<TAB>")
    assert "9 values (line 3: '100.0<TAB>100.0<TAB>238<TAB>41<TAB>mm<TAB>100.0<TAB>1<TAB>238<TAB>7')" in str(
        error
    )
    assert "cannot be matched" in str(error)


def test_trc_header_that_pairs_differently_by_white_space_and_by_tabs_is_refused(tmp_path):
    """An empty OrigDataRate cell and a cell '1 238': 8 tokens and 8 tab cells, which pair
    OrigDataRate with '1' or with ''; armocap does not choose."""
    values = "100.0\t100.0\t238\t41\tmm\t\t1 238\t238"
    path = trc_with_header(tmp_path, "both.trc", "PathFileType\t4\t(X/Y/Z)\tboth.trc", values)
    error = expect_error(path, "TRC header", match="pair differently by white space and by tabs")
    text = str(error)
    assert "line 2: 'DataRate<TAB>CameraRate" in text and "OrigNumFrames'" in text, text
    assert "line 3: '100.0<TAB>100.0<TAB>238<TAB>41<TAB>mm<TAB><TAB>1 238<TAB>238'" in text, text
    assert "OrigDataRate: '1' or ''" in text, text
