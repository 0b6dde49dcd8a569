"""The OpenSim exports: headers as OpenSim's own files, values read back, refusals, atomic writes.

The fixtures are header excerpts of OpenSim's tutorial files, from opensim-org/opensim-models:

- ``Tutorials/Computed_Muscle_Control/OutputReference/InverseKinematics/arm26_InverseKinematics.mot``
  and ``.../OutputReference/InverseDynamics/FilteredResults/arm26_InverseDynamics.sto``
  (commit a26e12cb6aaecb8b00fa937fbd19680cced90007), the outputs of OpenSim's IK and ID tools;
- ``Tutorials/Computed_Muscle_Control/InverseKinematics/arm26_elbow_flex.trc``
  (commit 8a187e2680a0d9e1f8b57f7124ceee29a5d1e4e8).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from armocap.errors import DataError
from armocap.io import opensim
from armocap.io.opensim import write_csv, write_mot, write_sto, write_trc
from armocap.io.readers import read_recording

ARM26_IK_MOT = (
    "Coordinates\n"
    "version=1\n"
    "nRows=121\n"
    "nColumns=3\n"
    "inDegrees=yes\n"
    "\n"
    "Units are S.I. units (second, meters, Newtons, ...)\n"
    "Angles are in degrees.\n"
    "\n"
    "endheader\n"
    "time\tr_shoulder_elev\tr_elbow_flex\n"
    "      0.00000000\t     -0.03394423\t     -0.05440752\n"
    "      0.00833333\t     -0.03657365\t      0.01417949\n"
)

ARM26_ID_STO = (
    "Inverse Dynamics\n"
    "version=1\n"
    "nRows=121\n"
    "nColumns=3\n"
    "inDegrees=no\n"
    "endheader\n"
    "time\tr_shoulder_elev_moment\tr_elbow_flex_moment\n"
    "     -0.00000020\t      0.07203129\t     -0.00419195\n"
    "      0.00833313\t      0.28479618\t      0.09611300\n"
)

ARM26_TRC = (
    "PathFileType\t4\t(X/Y/Z)\tarm26_elbow_flex_translated.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
    "120\t120\t121\t3\tmm\t120\t1\t121\n"
    "Frame#\tTime\tr_acromion\t\t\tr_humerus_epicondyle\t\t\tr_radius_styloid\t\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\t\n"
    "\n"
    "1\t0\t-13.05452443\t839.50547557\t169.5054756\t-12.55937962\t502.5856204\t199.9856204\t"
    "-13.12468341\t266.4303173\t251.4203173\t\n"
)

N = 121
RATE = 120.0


def _lines(text: str, n: int) -> list[str]:
    return text.splitlines(keepends=True)[:n]


def _angles(n: int = N) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t = np.arange(n) / RATE
    return t, {
        "sh_1": 0.3 * np.sin(t),
        "sh_2": -0.2 + 0.1 * t,
        "sh_3": np.cos(3 * t),
        "elbow_flexion": 1.2 * t,
        "forearm_pronation": -0.5 * t**2,
        "wrist_flexion": 0.1 * np.sin(5 * t),
        "wrist_deviation": -0.05 * np.ones(n),
    }


def _markers(n: int = N) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t = np.arange(n) / RATE
    rng = np.random.default_rng(3)
    markers = {m: rng.normal(0.0, 0.5, (n, 3)) for m in ("el_in", "el_out", "hand")}
    markers["hand"][5:9] = np.nan
    return t, markers


def _endheader(path) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines()) if line == "endheader")


# --- headers line for line -------------------------------------------------------------------


def test_mot_header_and_rows_are_those_of_opensims_ik_output(tmp_path):
    path = tmp_path / "ik.mot"
    t = np.arange(N) / RATE
    # the fixture's first two rows, in radians, then anything
    shoulder = np.radians(np.r_[-0.03394423, -0.03657365, np.zeros(N - 2)])
    elbow = np.radians(np.r_[-0.05440752, 0.01417949, np.zeros(N - 2)])
    write_mot(path, t, {"s": shoulder, "e": elbow}, names={"s": "r_shoulder_elev", "e": "r_elbow_flex"})
    assert _lines(path.read_text(), 13) == _lines(ARM26_IK_MOT, 13)


def test_sto_header_and_rows_are_those_of_opensims_id_output(tmp_path):
    path = tmp_path / "id.sto"
    t = np.r_[-0.00000020, 0.00833313, 0.00833313 + np.arange(1, N - 1) / RATE]
    columns = {
        "r_shoulder_elev_moment": np.r_[0.07203129, 0.28479618, np.zeros(N - 2)],
        "r_elbow_flex_moment": np.r_[-0.00419195, 0.09611300, np.zeros(N - 2)],
    }
    write_sto(path, t, columns, name="Inverse Dynamics")
    assert _lines(path.read_text(), 9) == _lines(ARM26_ID_STO, 9)


def test_trc_header_is_that_of_opensims_marker_file(tmp_path):
    path = tmp_path / "arm26_elbow_flex_translated.trc"
    t = np.arange(N) / RATE
    first = np.array(ARM26_TRC.splitlines()[6].split("\t")[2:11], float).reshape(3, 3)  # mm
    labels = ("r_acromion", "r_humerus_epicondyle", "r_radius_styloid")
    markers = {m: np.tile(xyz, (N, 1)) * 1e-3 for m, xyz in zip(labels, first)}
    write_trc(path, t, markers, units="mm", rate=RATE)
    ours, theirs = _lines(path.read_text(), 7), _lines(ARM26_TRC, 7)
    assert ours[:6] == theirs[:6]
    # the data row: the same cells (frame, time, 9 numbers, the closing tab), numbers to 1e-9 mm
    ours_cells, theirs_cells = ours[6].split("\t"), theirs[6].split("\t")
    assert len(ours_cells) == len(theirs_cells) == 2 + 9 + 1 and ours_cells[-1] == "\n"
    assert ours_cells[:2] == theirs_cells[:2]
    np.testing.assert_allclose(
        np.array(ours_cells[2:-1], float), np.array(theirs_cells[2:-1], float), rtol=0, atol=1e-9
    )


def test_default_names_are_opensims_coordinates_and_moments(tmp_path):
    t, angles = _angles()
    write_mot(tmp_path / "q.mot", t, angles)
    labels = (tmp_path / "q.mot").read_text().splitlines()[_endheader(tmp_path / "q.mot") + 1].split("\t")
    assert labels == ["time", "sh_1", "sh_2", "sh_3", "elbow_flexion", "pro_sup", "flexion", "deviation"]
    torques = {
        name: np.full(t.size, float(i))
        for i, name in enumerate(
            ["tau0", "tau1", "tau2", "elbow_flexion", "forearm_pronation", "wrist_flexion", "wrist_deviation"]
        )
    }
    write_sto(tmp_path / "tau.sto", t, torques)
    labels = (tmp_path / "tau.sto").read_text().splitlines()[6].split("\t")
    assert labels[4:] == ["elbow_flexion_moment", "pro_sup_moment", "flexion_moment", "deviation_moment"]
    assert labels[:4] == ["time", "tau0", "tau1", "tau2"]


# --- values read back ------------------------------------------------------------------------


@pytest.mark.parametrize("in_degrees", [True, False])
def test_mot_reads_back_with_pandas(tmp_path, in_degrees):
    path = tmp_path / "q.mot"
    t, angles = _angles()
    write_mot(path, t, angles, in_degrees=in_degrees)
    header = path.read_text().splitlines()[: _endheader(path)]
    assert header[3] == f"nColumns={len(angles) + 1}" and header[2] == f"nRows={N}"
    assert header[4] == f"inDegrees={'yes' if in_degrees else 'no'}"
    table = pd.read_csv(path, sep="\t", skiprows=_endheader(path) + 1)
    assert table.shape == (N, len(angles) + 1)
    np.testing.assert_allclose(table["time"], t, rtol=0, atol=5e-9)
    for name, exported in zip(angles, table.columns[1:]):
        values = np.radians(table[exported]) if in_degrees else table[exported]
        np.testing.assert_allclose(
            values, angles[name], rtol=0, atol=np.radians(5e-9) if in_degrees else 5e-9
        )


def test_trc_reads_back_with_armocaps_reader_and_with_pandas(tmp_path):
    path = tmp_path / "m.trc"
    t, markers = _markers()
    write_trc(path, t, markers, units="mm", rate=RATE)
    recording = read_recording(path)
    assert recording.labels == tuple(markers) and recording.rate == RATE and recording.source_units == "mm"
    np.testing.assert_array_equal(recording.times(), t)
    got = recording.positions(list(markers))
    want = np.stack(list(markers.values()), axis=1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    assert np.isnan(got[5:9, 2]).all() and not np.isnan(got[:5]).any()

    # pandas: the data block begins after the 5 header lines and the empty line (TRC layout)
    table = pd.read_csv(path, sep="\t", skiprows=6, header=None)
    assert table.shape == (N, 2 + 3 * len(markers) + 1)  # the closing tab: an empty last column
    assert table.iloc[:, -1].isna().all()
    np.testing.assert_array_equal(table[0], np.arange(1, N + 1))
    np.testing.assert_array_equal(table[1], t)
    np.testing.assert_allclose(table.iloc[:, 2:-1].to_numpy() * 1e-3, want.reshape(N, -1), rtol=0, atol=1e-15)
    names = pd.read_csv(path, sep="\t", skiprows=3, nrows=0).columns
    assert [c for c in names if not c.startswith("Unnamed")] == ["Frame#", "Time", *markers]


@pytest.mark.parametrize("units", ["m", "cm"])
def test_trc_units(tmp_path, units):
    path = tmp_path / "m.trc"
    t, markers = _markers(10)
    write_trc(path, t, markers, units=units, rate=np.float32(RATE))
    recording = read_recording(path)
    assert recording.source_units == units
    np.testing.assert_allclose(
        recording.positions(list(markers)), np.stack(list(markers.values()), 1), atol=1e-15
    )


def test_csv_round_trips_exactly(tmp_path):
    path = tmp_path / "table.csv"
    table = pd.DataFrame(
        {"t": np.arange(5) / 3, "x": [0.1, np.nan, -1e-300, 2.5e10, 1 / 7], "name": list("abcde")}
    )
    write_csv(path, table)
    back = pd.read_csv(path)
    pd.testing.assert_frame_equal(back, table, check_exact=True)
    assert path.read_text().splitlines()[0] == "t,x,name"


# --- determinism and atomic writes -----------------------------------------------------------


def test_the_same_input_gives_the_same_bytes(tmp_path):
    t, angles = _angles()
    _, markers = _markers()
    table = pd.DataFrame(angles)
    for k in (1, 2):
        write_mot(tmp_path / f"{k}.mot", t, angles)
        write_sto(tmp_path / f"{k}.sto", t, angles)
        write_trc(tmp_path / "trc" / str(k) / "m.trc", t, markers, rate=RATE)
        write_csv(tmp_path / f"{k}.csv", table)
    for ext in ("mot", "sto", "csv"):
        assert (tmp_path / f"1.{ext}").read_bytes() == (tmp_path / f"2.{ext}").read_bytes()
    assert (tmp_path / "trc/1/m.trc").read_bytes() == (tmp_path / "trc/2/m.trc").read_bytes()


def test_a_failed_write_leaves_no_file(tmp_path, monkeypatch):
    t, angles = _angles()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(opensim, "_storage_text", broken)
    with pytest.raises(OSError):
        write_mot(tmp_path / "q.mot", t, angles)
    assert list(tmp_path.iterdir()) == []


# --- refusals --------------------------------------------------------------------------------


def _refused(tmp_path, call, field: str, words: str) -> None:
    with pytest.raises(DataError, match=words) as info:
        call(tmp_path / "out")
    assert info.value.field == field
    assert list(tmp_path.iterdir()) == []  # neither the file nor a temporary one


def test_refusals_name_the_field_and_leave_no_file(tmp_path):
    t, angles = _angles(10)
    short = {**angles, "elbow_flexion": angles["elbow_flexion"][:-1]}
    backwards = t.copy()
    backwards[4] = backwards[3]
    holed = {**angles, "wrist_deviation": np.where(t > 0.02, np.nan, 0.0)}
    _refused(tmp_path, lambda p: write_mot(p, t, short), "elbow_flexion", "shape")
    _refused(tmp_path, lambda p: write_mot(p, backwards, angles), "time", "increase strictly")
    _refused(tmp_path, lambda p: write_mot(p, t, holed), "wrist_deviation", "no missing values")
    _refused(tmp_path, lambda p: write_sto(p, t, {"tau0": np.r_[np.ones(9), np.nan]}), "tau0", "row 9")
    _refused(
        tmp_path, lambda p: write_mot(p, t, angles, names={"elbow": "elbow_flexion"}), "elbow", "not among"
    )
    _refused(tmp_path, lambda p: write_mot(p, t, angles, names={"sh_1": "a", "sh_2": "a"}), "sh_2", "both")
    _refused(tmp_path, lambda p: write_mot(p, t, {"my angle": t}), "my angle", "without spaces")
    _refused(tmp_path, lambda p: write_mot(p, t, {"time": t}), "time", "named 'time'")
    _refused(tmp_path, lambda p: write_mot(p, t, {}), "columns", "no columns")
    _refused(tmp_path, lambda p: write_mot(p, t, angles, name="a\nb"), "name", "one non-empty line")

    _, markers = _markers(10)
    partial = {**markers, "el_in": markers["el_in"].copy()}
    partial["el_in"][2, 0] = np.nan
    _refused(tmp_path, lambda p: write_trc(p, t, markers, rate=RATE, units="in"), "units", "units")
    _refused(tmp_path, lambda p: write_trc(p, t, markers, rate=0.0), "rate", "positive")
    _refused(tmp_path, lambda p: write_trc(p, t, markers, rate="fast"), "rate", "positive")
    _refused(tmp_path, lambda p: write_trc(p, t, markers, rate=100.0), "rate", "1/rate")
    _refused(tmp_path, lambda p: write_trc(p, t, partial, rate=RATE), "el_in", "only some")
    _refused(tmp_path, lambda p: write_trc(p, t, {"a": np.zeros((9, 3))}, rate=RATE), "a", "shape")
    _refused(tmp_path, lambda p: write_trc(p, backwards, markers, rate=RATE), "time", "increase strictly")
    _refused(tmp_path, lambda p: write_csv(p, pd.DataFrame([[1, 2]], columns=["a", "a"])), "a", "twice")
    _refused(tmp_path, lambda p: write_csv(p, {"a": [1]}), "table", "DataFrame")
