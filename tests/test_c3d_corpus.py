"""Every C3D file armocap is tested on reads as ezc3d reads it, or is refused for having no markers.

The corpus: the C3D files of ezc3d's own test suite (Optotrak, Qualisys, Kistler force plates,
Qualisys type-3 force plates, a Theia rotation file), which are not part of the project: they
are read from ``../shared/realdata/c3d-vendors/`` beside the checkout. Where ``CI`` is set a
missing file fails the test; elsewhere it skips. Beside them, the C3D files the project's tests
write (float and integer storage, with and without analog channels, a parameter section that
ends on the byte before the data, a file of analog channels only).

A file with 3D points reads with ezc3d's point count, frame count and rate, and its coordinates
equal ezc3d's in metres to the file's precision (float storage: half a float32 step, 2**-24
relative; integer storage: half of POINT:SCALE), NaN exactly where ezc3d's residual is negative.
A file without points is refused with "no 3D points (POINT:USED = 0)", never as damaged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import c3d_util as u
from armocap.errors import DataError
from armocap.io.common import LENGTH_UNITS
from armocap.io.readers import read_recording
from armocap.io.writers import write_c3d
from workflow_util import REALDATA, real_recordings

CORPUS = REALDATA / "c3d-vendors"
VENDOR_FILES = ("C3DRotationExample.c3d", "FP_Type3.c3d", "Kistler.c3d", "Optotrak.c3d", "Qualisys.c3d")
WRITTEN = ("float", "integer", "analog", "analog_integer", "last_byte", "analog_only")


def written_file(folder: Path, name: str) -> Path:
    """One of the project's own C3D test files (see the module docstring)."""
    path = folder / f"{name}.c3d"
    n = 40
    t = np.arange(n) / 50.0
    positions = {
        f"M{i}": np.column_stack(
            [0.3 * i + 0.1 * np.sin(2 * t), 1.0 + 0.05 * np.cos(3 * t), 0.2 + 0.01 * i + 0 * t]
        )
        for i in range(5)
    }
    positions["M2"][5:9] = np.nan
    analog = np.column_stack([np.sin(np.arange(n * 4) / 5.0), np.cos(np.arange(n * 4) / 3.0)])
    if name in ("float", "integer"):
        write_c3d(path, t, positions, rate=50.0, integer=name == "integer")
    elif name in ("analog", "analog_integer"):
        write_c3d(
            path, t, positions, rate=50.0, integer=name.endswith("integer"), analog=analog, analog_rate=200.0
        )
    elif name == "last_byte":
        u.ending_on_the_last_byte(path, n_points=4, n_frames=30)
    else:  # analog channels and force plates only, the parameter section ending as Kistler's
        raw = u.ending_on_the_last_byte(path, n_points=2, n_frames=30, analog_channels=4, plates=2)
        path.write_bytes(u.without_points(raw))
    return path


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("written")
    return {name: written_file(folder, name) for name in WRITTEN}


def ezc3d_reading(path: Path) -> dict:
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    parameters = c3d["parameters"]["POINT"]
    return {
        "points": np.asarray(c3d["data"]["points"], dtype=np.float64),
        "residuals": np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64),
        "rate": float(np.ravel(parameters["RATE"]["value"])[0]),
        "scale": float(np.ravel(parameters["SCALE"]["value"])[0]),
        "units": str(np.ravel(parameters["UNITS"]["value"])[0]).strip()
        if parameters["UNITS"]["value"]
        else "",
    }


def check_as_ezc3d_reads_it(path: Path) -> None:
    want = ezc3d_reading(path)
    n_points, n_frames = want["points"].shape[1:]
    if n_points == 0:
        with pytest.raises(DataError) as info:
            read_recording(path, trial="corpus")
        text = str(info.value)
        assert "field 'POINT:USED'" in text and "no 3D points (POINT:USED = 0)" in text, text
        assert "damaged" not in text, text
        return
    recording = read_recording(path, trial="corpus")
    assert len(recording.labels) == n_points and recording.n_frames == n_frames
    assert recording.rate == want["rate"]
    xyz = want["points"][:3].transpose(2, 1, 0) * LENGTH_UNITS[recording.source_units]
    occluded = (want["residuals"][0].T < 0) | np.isnan(xyz).any(axis=2)
    got = recording.positions(list(recording.labels))
    np.testing.assert_array_equal(np.isnan(got).any(axis=2), occluded)
    if want["scale"] < 0:  # float32 storage
        tol = np.abs(xyz[~occluded]) * 2.0**-24
    else:  # int16 steps of POINT:SCALE file units
        tol = 0.5 * want["scale"] * LENGTH_UNITS[recording.source_units]
    assert (np.abs(got[~occluded] - xyz[~occluded]) <= tol).all()


@pytest.mark.parametrize("name", VENDOR_FILES)
def test_each_vendor_file_reads_as_ezc3d_reads_it_or_is_refused_for_having_no_markers(name) -> None:
    real_recordings(*(CORPUS / n for n in VENDOR_FILES))
    check_as_ezc3d_reads_it(CORPUS / name)


def test_the_vendor_corpus_holds_what_its_description_says() -> None:
    """Optotrak and Qualisys have markers; Kistler and the Theia rotation file have none, and say
    what they hold; the type-3 force-plate file has markers too (34 points)."""
    real_recordings(*(CORPUS / n for n in VENDOR_FILES))
    optotrak = read_recording(CORPUS / "Optotrak.c3d")
    assert (len(optotrak.labels), optotrak.n_frames, optotrak.rate) == (54, 29, 30.0)
    (warning,) = optotrak.meta["warnings"]
    assert warning in optotrak.meta["notes"]
    assert "POINT:FRAMES announces 1149 frames" in warning and "the data block holds 29," in warning
    assert "truncated exactly at a frame boundary would look the same" in warning
    qualisys = read_recording(CORPUS / "Qualisys.c3d")
    assert (len(qualisys.labels), qualisys.n_frames, qualisys.rate) == (55, 340, 200.0)
    assert qualisys.meta["notes"] == [] and qualisys.meta["warnings"] == []
    plates = read_recording(CORPUS / "FP_Type3.c3d")
    assert (len(plates.labels), plates.n_frames, plates.rate) == (34, 2, 250.0)
    for name, holds in [
        ("Kistler.c3d", "16 analog channels at 600 Hz and 2 force plates"),
        ("C3DRotationExample.c3d", "21 rotations"),
    ]:
        with pytest.raises(DataError, match=r"no 3D points \(POINT:USED = 0\)") as info:
            read_recording(CORPUS / name)
        assert holds in str(info.value)


@pytest.mark.parametrize("name", WRITTEN)
def test_each_written_file_reads_as_ezc3d_reads_it_or_is_refused_for_having_no_markers(corpus, name) -> None:
    check_as_ezc3d_reads_it(corpus[name])
