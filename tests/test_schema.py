"""The schema file: round trip, in-place updates, validation with line numbers."""

from __future__ import annotations

import pytest

from tuilabel.core.schema import (
    ISSUES,
    SchemaError,
    SchemaRow,
    read_schema,
    update_schema,
    write_schema,
)


def test_round_trip_and_update_in_place(tmp_path):
    f = tmp_path / "schema.csv"
    a = SchemaRow("ann", "a.mp4", 100, 90, 5, 61.25, ("glare", "curves"), "sunny, late")
    b = SchemaRow("bob", "a.mp4", 100, 10, 1, 5.0)
    write_schema(f, [a, b])
    assert f.read_text().splitlines()[0] == (
        "annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes"
    )
    back = read_schema(f)
    assert back[1] == b and back[0].notes == "sunny, late" and back[0].issues == ("glare", "curves")
    update_schema(f, SchemaRow("ann", "a.mp4", 100, 100, 6, 70.0, ("glare",)))
    rows = read_schema(f)
    assert [r.annotator for r in rows] == ["ann", "bob"] and rows[0].keyframes == 6


def test_issue_toggle_keeps_table_order():
    r = SchemaRow("a", "v").with_issue("two_paths", True).with_issue("curves", True)
    assert r.issues == ("curves", "two_paths")
    assert r.with_issue("curves", False).issues == ("two_paths",)
    assert len(ISSUES) == 11


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("a,v.mp4,x,1,1,2,,", ":2: frames 'x': expected a whole number"),
        ("a,v.mp4,10,1,1,-2,,", ":2: active_seconds '-2': expected a number in [0, 320000000]"),
        ("a,v.mp4,10,1,1,2,sunburn,", ":2: unknown issue(s) sunburn"),
        (",v.mp4,10,1,1,2,,", ":2: annotator and video must not be empty"),
    ],
)
def test_bad_rows_are_named(tmp_path, line, message):
    f = tmp_path / "schema.csv"
    f.write_text(
        "annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes\n"
        + line
        + "\n"
    )
    with pytest.raises(SchemaError) as e:
        read_schema(f)
    assert message in str(e.value) and str(f) in str(e.value)


def test_duplicate_rows(tmp_path):
    f = tmp_path / "schema.csv"
    f.write_text("annotator,video\na,v\na,v\n")
    with pytest.raises(SchemaError, match="duplicate of line 2"):
        read_schema(f)


def test_missing_file_is_empty(tmp_path):
    assert read_schema(tmp_path / "none.csv") == []
