"""The operator's CSV with bonds: written and read back, the fibers-only form kept for files without a bond,
and a bond row that is half filled named with its line."""

from __future__ import annotations

import numpy as np
import pytest

from fibrobot_core.errors import BadInputError
from fibrobot_core.grasp.operator_csv import operator_csv_text, read_operator_file


def test_fibers_and_bonds_round_trip(tmp_path):
    rows = [("a.png", "fiber", np.array([[10.5, 20.0], [30.0, 40.25]])),
            ("a.png", "bond", np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])),
            ("b.png", "fiber", np.array([[7.0, 8.0], [9.0, 10.0]]))]
    path = tmp_path / "op.csv"
    path.write_text(operator_csv_text(rows))
    assert path.read_text().splitlines()[:2] == ["image,u1,v1,u2,v2,u3,v3", "a.png,10.5,20,30,40.25,,"]
    back = read_operator_file(path)
    assert [(n, k) for n, k, _ in back.rows] == [(n, k) for n, k, _ in rows]
    for (_, _, a), (_, _, b) in zip(back.rows, rows):
        assert np.allclose(a, b)
    assert sorted(back.fibers) == ["a.png", "b.png"] and list(back.bonds) == ["a.png"]


def test_a_file_without_bonds_keeps_the_first_form(tmp_path):
    text = operator_csv_text([("a.png", "fiber", np.array([[1.0, 2.0], [3.0, 4.0]]))])
    assert text.splitlines() == ["image,u1,v1,u2,v2", "a.png,1,2,3,4"]


@pytest.mark.parametrize("line, message", [
    ("a.png,1,2,3,4,5,", "line 2: u1,v1,u2,v2,u3,v3 must be numbers.*both u3 and v3"),
    ("a.png,1,2,3,4,5,6,7", "line 2: expected 7 columns"),
    (",1,2,3,4,5,6", "line 2: the image column is empty"),
])
def test_a_bad_bond_row_is_named(tmp_path, line, message):
    path = tmp_path / "op.csv"
    path.write_text("image,u1,v1,u2,v2,u3,v3\n" + line + "\n")
    with pytest.raises(BadInputError, match=message):
        read_operator_file(path)


def test_a_bond_with_two_points_is_refused_when_written():
    with pytest.raises(BadInputError, match="a bond has 3 points, not 2"):
        operator_csv_text([("a.png", "bond", np.array([[1.0, 2.0], [3.0, 4.0]]))])
