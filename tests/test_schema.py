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
        "annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes,keys"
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


def test_keys_column_round_trips_and_old_files_without_it_still_read(tmp_path):
    """Keys pressed are written as a trailing column and read back; a row written before
    the column (or a file without it) reads with keys None, and is written back empty."""
    f = tmp_path / "schema.csv"
    write_schema(
        f, [SchemaRow("ann", "a.mp4", 100, 90, 5, 61.2, keys=812), SchemaRow("b", "a.mp4")]
    )
    assert f.read_text().splitlines()[1:] == [
        "ann,a.mp4,100,90,5,61.2,,,812",
        "b,a.mp4,0,0,0,0.0,,,",
    ]
    assert [r.keys for r in read_schema(f)] == [812, None]
    old = tmp_path / "old.csv"
    old.write_text(
        "annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes\n"
        "ann,a.mp4,100,90,5,61.2,glare,sunny\n"
    )
    (row,) = read_schema(old)
    assert row.keys is None and row.issues == ("glare",) and row.notes == "sunny"
    update_schema(old, SchemaRow("bob", "a.mp4", keys=3))
    assert [r.keys for r in read_schema(old)] == [None, 3]


@pytest.mark.parametrize("bad", ["-1", "2.5", "many", "1e99"])
def test_a_bad_keys_count_is_named_with_its_line(tmp_path, bad):
    f = tmp_path / "schema.csv"
    f.write_text(
        "annotator,video,frames,labeled_frames,keyframes,active_seconds,issues,notes,keys\n"
        "ann,a.mp4,10,1,1,1.0,,,4\n"
        f"bob,a.mp4,10,1,1,1.0,,,{bad}\n"
    )
    with pytest.raises(SchemaError, match=r"schema\.csv:3: keys"):
        read_schema(f)


def test_a_keys_count_the_reader_refuses_is_never_written():
    with pytest.raises(ValueError, match="keys"):
        SchemaRow("ann", "a.mp4", keys=-1)
