"""The onset detector and the lab-angles reader on the UE ADL database's own angles files.

The ``<trial>angles.csv`` files run from the movement's onset to its offset at 3 % of peak finger
velocity (the fingertip marker RFTP), at the recording's 100 Hz. The detector's default window
(RFTP, 3 %, 10 Hz low-pass, span 'whole') is compared with the file's row count, and the onset with
the frame at which the file's ``Finger Velocity`` column best matches RFTP's speed (the lab's
true first frame). Read in place from ``../shared/realdata/ue_adldatabase/``: where ``CI`` is set a
missing file fails the test, elsewhere it skips.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from armocap.analysis.reference import compare_angles
from armocap.io.readers import read_recording
from armocap.io.reference import read_reference
from armocap.preprocess.onset import marker_speed, movement_window
from workflow_util import REALDATA, real_recordings

DATA = REALDATA / "ue_adldatabase"
TRIALS = [f"{s}{task}" for s in ("ADL001", "ADL003", "ADL004", "ADL005") for task in ("DR1", "FR1")]
ROW_TOLERANCE = 20
"""frames: the largest |rows - window frames| measured is 17 (ADL005FR1, the reach's offset)."""
ONSET_TOLERANCE = 6
"""frames: the largest |onset - the lab's first frame| measured is 6 (ADL004DR1)."""


def lab_first_frame(speed: np.ndarray, finger_velocity: np.ndarray) -> int:
    n = len(finger_velocity)
    corr = [np.corrcoef(speed[i : i + n], finger_velocity)[0, 1] for i in range(len(speed) - n + 1)]
    return int(np.argmax(corr))


def measure(trial: str) -> dict:
    rec = read_recording(DATA / f"{trial}.csv", "vicon_csv", trial=trial)
    t = rec.times()
    pos = rec.positions([rec.resolve_label("RFTP")])[:, 0]
    _, _, window = movement_window(t, pos, marker="RFTP", trial=trial, file=str(rec.path))
    angles = pd.read_csv(DATA / f"{trial}angles.csv")
    first = lab_first_frame(marker_speed(t, pos), angles["Finger Velocity"].to_numpy())
    return {
        "rows": len(angles),
        "frames": window["n_frames"],
        "onset": window["onset_frame"],
        "lab_first": first,
        "lab_last": first + len(angles) - 1,
        "offset": window["offset_frame"],
        "window": window,
        "rate": rec.rate,
        "t": t,
    }


@pytest.mark.parametrize("trial", TRIALS)
def test_the_onset_window_matches_the_angles_rows(trial: str) -> None:
    real_recordings(DATA / f"{trial}.csv", DATA / f"{trial}angles.csv")
    m = measure(trial)
    print(
        f"{trial}: rows {m['rows']}, window {m['onset']}-{m['offset']} ({m['frames']} frames, "
        f"{m['frames'] - m['rows']:+d}); lab's frames {m['lab_first']}-{m['lab_last']} "
        f"(onset {m['onset'] - m['lab_first']:+d}, offset {m['offset'] - m['lab_last']:+d})"
    )
    assert m["rate"] == 100.0
    assert abs(m["frames"] - m["rows"]) <= ROW_TOLERANCE
    assert abs(m["onset"] - m["lab_first"]) <= ONSET_TOLERANCE
    if trial == "ADL001DR1":
        assert abs(m["frames"] - m["rows"]) <= 2


def test_the_lab_elbow_angle_on_the_recording_clock() -> None:
    trial = "ADL001DR1"
    real_recordings(DATA / f"{trial}.csv", DATA / f"{trial}angles.csv")
    m = measure(trial)
    ref = read_reference(
        DATA / f"{trial}angles.csv",
        columns={"elbow_flexion": "elbow flexion-extension"},
        time={"onset": "RFTP", "threshold": 0.03},
        window=m["window"],
        recording_rate=m["rate"],
        trial=trial,
    )
    assert ref["t"].iloc[0] == m["t"][m["onset"]] and len(ref) == m["rows"]
    # the same table shifted to the lab's true first frame: a pure time shift of 2 frames
    shifted = ref.assign(t=ref["t"] + (m["lab_first"] - m["onset"]) / m["rate"]).rename(
        columns={"elbow_flexion": "elbow_flexion_deg"}
    )
    row = compare_angles(shifted, ref).iloc[0]
    assert row["corr"] > 0.99 and row["n"] > 0.99 * m["rows"] - 3
