"""Result-file writers: the pandas-free column table is byte-identical to the pandas one."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from armocap.files import read_columns, write_columns_atomic, write_tsv_atomic


def _columns(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = 150
    cols = {"t": 0.2 + 0.01 * np.arange(n), "count": np.arange(n, dtype=float)}
    for i in range(8):
        x = rng.standard_normal(n) * 10.0 ** rng.integers(-310, 300, n)  # subnormal to huge
        x[rng.random(n) < 0.15] = np.nan
        x[rng.random(n) < 0.05] = -0.0
        x[rng.random(n) < 0.05] = 3.0
        cols[f"c{i}"] = x
    return cols


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_column_writer_matches_pandas_byte_for_byte(tmp_path, seed) -> None:
    cols = _columns(seed)
    write_columns_atomic(tmp_path / "a.tsv", cols)
    write_tsv_atomic(tmp_path / "b.tsv", pd.DataFrame(cols))
    assert (tmp_path / "a.tsv").read_bytes() == (tmp_path / "b.tsv").read_bytes()


def test_column_table_round_trips_exactly(tmp_path) -> None:
    cols = _columns(3)
    write_columns_atomic(tmp_path / "a.tsv", cols)
    back = read_columns(tmp_path / "a.tsv")
    assert list(back) == list(cols)
    for name, values in cols.items():
        np.testing.assert_array_equal(back[name], values)  # NaN where NaN, every double exact
    np.testing.assert_array_equal(np.signbit(back["c0"]), np.signbit(cols["c0"]))  # -0.0 kept
    pandas_back = pd.read_csv(tmp_path / "a.tsv", sep="\t")
    np.testing.assert_array_equal(pandas_back.to_numpy(), np.column_stack(list(cols.values())))


def test_column_reader_names_the_bad_cell(tmp_path) -> None:
    path = tmp_path / "bad.tsv"
    path.write_text("t\tq0\n0.0\t1.0\n0.01\tabc\n")
    with pytest.raises(ValueError, match=r"line 3, column 'q0': 'abc' is not a number"):
        read_columns(path)
    path.write_text("t\tq0\n0.0\t1.0\n0.01\n")
    with pytest.raises(ValueError, match="line 3 has 1 cells, the header 2"):
        read_columns(path)
    path.write_text("")
    with pytest.raises(ValueError, match="empty"):
        read_columns(path)


def test_column_writer_refuses_ragged_columns(tmp_path) -> None:
    with pytest.raises(ValueError, match="unequal length"):
        write_columns_atomic(tmp_path / "r.tsv", {"a": np.zeros(3), "b": np.zeros(2)})
    assert not list(tmp_path.iterdir())  # nothing left behind
