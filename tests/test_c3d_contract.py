"""The C3D pre-check's contract: it refuses only what would crash, hang or mislead ezc3d.

armocap checks a C3D file's header and parameter section in Python before ezc3d reads it
(:func:`armocap.io.c3d._c3d_layout`). For each of its refusal rules this holds a file that
breaks the rule, written here by ezc3d and changed at one field, and shows why the rule
exists: left to itself (in a child process, as a segmentation fault would end this one), ezc3d
crashes, hangs, allocates without bound, fails with an error that names no field, or returns
other numbers than the undamaged file holds (points, analog samples, frame count or rate). A rule whose file ezc3d
read right would refuse a readable file: the test fails then. armocap, for its part, refuses
each file with a DataError naming the file and the field.

Refusing a file without 3D points (rule 5) is not about ezc3d, which reads it: armocap needs
markers. That rule is tested in tests/test_readers.py and tests/test_c3d_corpus.py.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import c3d_util as u
from armocap.errors import DataError
from armocap.io.readers import read_recording

PROBE = """
import resource
import sys
resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
import ezc3d
import numpy as np
c3d = ezc3d.c3d(sys.argv[1])
np.savez(sys.argv[2], points=c3d["data"]["points"], analogs=c3d["data"]["analogs"],
         rate=np.asarray(c3d["parameters"]["POINT"]["RATE"]["value"], dtype=float))
"""
HANG_S = 30.0
"""A read that takes this long (a file of a few kB) hangs."""
MEMORY = 1024**3
"""The child's address space (bytes): a read that needs more allocates without bound."""


def ezc3d_outcome(path: Path, truth: dict[str, np.ndarray]) -> str:
    """What ezc3d alone does with ``path``: 'crash', 'hang', 'allocates without bound',
    'error' (one that names no field), 'wrong' (other numbers than ``truth``) or 'right'."""
    out = path.with_suffix(".npz")
    probe = PROBE.replace("MEMORY", str(MEMORY))
    try:
        run = subprocess.run(
            [sys.executable, "-c", probe, str(path), str(out)], capture_output=True, timeout=HANG_S
        )
    except subprocess.TimeoutExpired:
        return "hang"
    if b"MemoryError" in run.stderr or b"bad_alloc" in run.stderr:
        return "allocates without bound"
    if run.returncode < 0:
        return "crash"
    if run.returncode != 0:
        return "error"
    with np.load(out) as read:
        for key, want in truth.items():
            got = read[key]
            if got.shape != want.shape or not np.allclose(got, want, rtol=0, atol=1e-9, equal_nan=True):
                return "wrong"
    return "right"


def read_truth(raw: bytes, path: Path) -> dict[str, np.ndarray]:
    """What ezc3d reads from the undamaged file."""
    import ezc3d

    path.write_bytes(raw)
    c3d = ezc3d.c3d(str(path))
    return {
        "points": np.asarray(c3d["data"]["points"]),
        "analogs": np.asarray(c3d["data"]["analogs"]),
        "rate": np.asarray(c3d["parameters"]["POINT"]["RATE"]["value"], dtype=float),
    }


def _param_start(raw: bytes) -> int:
    return (raw[0] - 1) * u.BLOCK


def _last(raw: bytes) -> u.Record:
    return u.records(raw)[0][-1]


Damage = Callable[[bytes], bytes]
CASES: list[tuple[str, str, Damage, str | Callable[[bytes], str], str]] = [
    # (rule and what is damaged, base file, damage, field (or its start), words of the message)
    ("1 cut inside the parameter block", "plain", lambda r: r[:600], "C3D header", "fewer than a C3D header"),
    ("1 key byte", "plain", lambda r: u.patched(r, (1, "<B", 0x51)), "C3D header", "not a C3D file"),
    (
        "2 parameter section outside the file",
        "plain",
        lambda r: u.patched(r, (0, "<B", 250)),
        "C3D header",
        "parameter section at block 250",
    ),
    (
        "2 unknown processor",
        "plain",
        lambda r: u.patched(r, (_param_start(r) + 3, "<B", 99)),
        "C3D parameters",
        "unknown processor type 99",
    ),
    (
        "2 MIPS processor",
        "plain",
        lambda r: u.patched(r, (_param_start(r) + 3, "<B", 86)),
        "C3D parameters",
        "MIPS",
    ),
    (
        "3 data in the parameter section",
        "plain",
        lambda r: u.header_words(r, data_block=r[0]),
        "C3D header",
        "not after the parameter section",
    ),
    (
        "3 data beyond the file",
        "plain",
        lambda r: u.header_words(r, data_block=200),
        "C3D header",
        "not after the parameter section",
    ),
    (
        "3 header's data block one block on",
        "plain",
        lambda r: u.header_words(r, data_block=r[16] + 1),
        "POINT:DATA_START",
        "POINT:DATA_START at block",
    ),
    (
        "4 group id 0",
        "plain",
        lambda r: u.patched(r, (u.record(r, "POINT", "RATE").offset + 1, "<b", 0)),
        "C3D parameters",
        "group id 0",
    ),
    (
        "4 name past the section",
        "padded",
        lambda r: u.patched(r, (_last(r).offset, "<b", 127)),
        lambda r: f"{_last(r).group}:{_last(r).name}",  # and the bytes after it, as its name
        "runs past the parameter section",
    ),
    (
        "4 unknown type",
        "plain",
        lambda r: u.patched(r, (u.record(r, "POINT", "RATE").values - 2, "<b", 9)),
        "POINT:RATE",
        "type 9",
    ),
    (
        "4 eight dimensions",
        "plain",
        lambda r: u.patched(r, (u.record(r, "POINT", "LABELS").values - 3, "<B", 8)),
        "POINT:LABELS",
        "8 dimensions",
    ),
    (
        "4 pointer outside the section",
        "plain",
        lambda r: u.patched(r, (u.record(r, "POINT", "RATE").values - 4, "<h", 0x7F00)),
        "POINT:RATE",
        "outside",
    ),
    (
        "4 no end record",
        "padded",
        lambda r: u.patched(r, (u.data_start(r) - 1, "<B", 5)),
        "C3D parameters",
        "without an end record",
    ),
    (
        "4 POINT:FRAMES stored as a float",
        "plain",
        lambda r: u.retyped(r, "POINT", "FRAMES", 4),
        "POINT:FRAMES",
        "stored as a float",
    ),
    (
        "6 data cut inside a frame",
        "plain",
        lambda r: r[: u.data_start(r) + 700],
        "POINT:FRAMES",
        "truncated",
    ),
    (
        "6 POINT:FRAMES lowered",
        "plain",
        lambda r: u.set_parameter(r, "POINT", "FRAMES", 30),
        "POINT:FRAMES",
        "the size of the header's layout",
    ),
    (
        "6 POINT:FRAMES raised",
        "plain",
        lambda r: u.set_parameter(r, "POINT", "FRAMES", 90),
        "POINT:FRAMES",
        "which hold the header's layout instead",
    ),
    (
        "6 POINT:FRAMES and the header's range lowered apart",
        "plain",
        lambda r: u.header_words(u.set_parameter(r, "POINT", "FRAMES", 30), last=45),
        "POINT:FRAMES",
        "holds neither the parameter section's layout",
    ),
    (
        "6 POINT:USED lowered",
        "plain",
        lambda r: u.set_parameter(r, "POINT", "USED", 5),
        "POINT:USED",
        "disagree on POINT:USED",
    ),
    (
        "6 ANALOG:USED raised",
        "analog",
        lambda r: u.set_parameter(r, "ANALOG", "USED", 3),
        "ANALOG:USED",
        "disagree on ANALOG:USED",
    ),
    (
        "6 no frame count",
        "plain",
        lambda r: u.header_words(u.set_parameter(r, "POINT", "FRAMES", 0), first=5, last=1),
        "POINT:FRAMES",
        "gives no frame count",
    ),
    (
        "6 POINT:SCALE 0",
        "plain",
        lambda r: u.set_parameter(r, "POINT", "SCALE", 0.0),
        "POINT:SCALE",
        "every coordinate would be 0",
    ),
    (
        "6 POINT:SCALE -0",
        "plain",
        lambda r: u.set_parameter(r, "POINT", "SCALE", -0.0),
        "POINT:SCALE",
        "every coordinate would be 0",
    ),
    (
        "6 POINT:RATE negative",
        "plain",
        lambda r: u.set_parameter(r, "POINT", "RATE", -100.0),
        "POINT:RATE",
        "positive number",
    ),
    (
        "6 ANALOG:RATE negative",
        "analog",
        lambda r: u.set_parameter(r, "ANALOG", "RATE", -1000.0),
        "ANALOG:RATE",
        "not a number of analog samples per frame",
    ),
    (
        "7 ANALOG:SCALE renamed",
        "analog",
        lambda r: u.rename(r, "ANALOG", "SCALE", "SCALX"),
        "ANALOG:SCALE",
        "gives 0 values for 2 analog channels",
    ),
    (
        "7 ANALOG:OFFSET renamed",
        "analog",
        lambda r: u.rename(r, "ANALOG", "OFFSET", "OFFSEX"),
        "ANALOG:OFFSET",
        "gives 0 values for 2 analog channels",
    ),
    (
        "7 ANALOG:GEN_SCALE renamed",
        "gen_scale",
        lambda r: u.rename(r, "ANALOG", "GEN_SCALE", "GEN_SCALX"),
        "ANALOG:GEN_SCALE",
        "missing",
    ),
    (
        "7 header stores integers, POINT:SCALE floats",
        "analog",
        lambda r: u.header_words(r, scale=1.0),
        "POINT:SCALE",
        "read the points one way and the 2 analog channels the other",
    ),
    (
        "7 header's scale -0, POINT:SCALE floats",
        "analog",
        lambda r: u.header_words(r, scale=-0.0),
        "POINT:SCALE",
        "read the points one way and the 2 analog channels the other",
    ),
]


OBSERVED = {
    "1 cut inside the parameter block": "error",
    "1 key byte": "error",
    "2 parameter section outside the file": "error",
    "2 unknown processor": "error",
    "2 MIPS processor": "error",
    "3 data in the parameter section": "wrong",
    "3 data beyond the file": "error",
    "3 header's data block one block on": "wrong",
    "4 group id 0": "error",
    "4 name past the section": "error",
    "4 unknown type": "error",
    "4 eight dimensions": "allocates without bound",
    "4 pointer outside the section": "error",
    "4 no end record": "error",
    "4 POINT:FRAMES stored as a float": "error",
    "6 data cut inside a frame": "wrong",
    "6 POINT:FRAMES lowered": "wrong",
    "6 POINT:FRAMES raised": "wrong",
    "6 POINT:FRAMES and the header's range lowered apart": "wrong",
    "6 POINT:USED lowered": "wrong",
    "6 ANALOG:USED raised": "wrong",
    "6 no frame count": "wrong",
    "6 POINT:SCALE 0": "wrong",
    "6 POINT:SCALE -0": "wrong",
    "6 POINT:RATE negative": "wrong",
    "6 ANALOG:RATE negative": "error",
    "7 ANALOG:SCALE renamed": "crash",
    "7 ANALOG:OFFSET renamed": "crash",
    "7 ANALOG:GEN_SCALE renamed": "wrong",
    "7 header stores integers, POINT:SCALE floats": "wrong",
    "7 header's scale -0, POINT:SCALE floats": "wrong",
}
"""What ezc3d 1.7.2 does with each file, for the reader: the test asserts only that ezc3d does not
read it right, as another ezc3d version may fail another way."""


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> dict[str, bytes]:
    """The undamaged files: 6 points x 60 frames at 100 Hz, float storage; 'analog' adds 2
    channels at 1000 Hz, 'gen_scale' sets their ANALOG:GEN_SCALE to 0.5; 'padded' ends its
    parameter section on the byte before the data."""
    folder = tmp_path_factory.mktemp("contract")
    analog = u.ezc3d_file(folder / "analog.c3d", n_points=6, n_frames=60, analog_channels=2)
    return {
        "plain": u.ezc3d_file(folder / "plain.c3d", n_points=6, n_frames=60),
        "analog": analog,
        "gen_scale": u.set_parameter(analog, "ANALOG", "GEN_SCALE", 0.5),
        "padded": u.ending_on_the_last_byte(folder / "padded.c3d", n_points=6, n_frames=60),
    }


def test_every_undamaged_base_reads(bases, tmp_path) -> None:
    for name, raw in bases.items():
        (tmp_path / f"{name}.c3d").write_bytes(raw)
        recording = read_recording(tmp_path / f"{name}.c3d")
        assert recording.n_frames == 60 and len(recording.labels) == 6, name
        assert recording.meta["notes"] == [], name


@pytest.mark.parametrize(("case", "base", "damage", "field", "words"), CASES, ids=[c[0] for c in CASES])
def test_each_refusal_rule_guards_against_what_ezc3d_would_do(
    bases, tmp_path, case, base, damage, field, words
) -> None:
    truth = read_truth(bases[base], tmp_path / "truth.c3d")
    path = tmp_path / "damaged.c3d"
    path.write_bytes(damage(bases[base]))
    with pytest.raises(DataError) as info:
        read_recording(path, trial="t")
    text = str(info.value)
    named = field(bases[base]) if callable(field) else field
    assert f"field '{named}" in text and "damaged.c3d" in text and words in text, text
    outcome = ezc3d_outcome(path, truth)
    assert outcome != "right", f"{case}: ezc3d reads it right, yet it is refused: {text}"


def test_the_table_of_observed_outcomes_covers_exactly_the_cases() -> None:
    """OBSERVED says, for each case and no other, what ezc3d does: none reads it right."""
    names = [c[0] for c in CASES]
    assert len(set(names)) == len(names)
    assert set(OBSERVED) == set(names), set(OBSERVED) ^ set(names)
    assert set(OBSERVED.values()) <= {"crash", "hang", "allocates without bound", "error", "wrong"}
