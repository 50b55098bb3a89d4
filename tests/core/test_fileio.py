"""Atomic writes, strict UTF-8 reads and JSON-ready values."""

import json
import math

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError, ModelFileError
from seds_casadi.core.fileio import jsonable, read_utf8, write_json_atomic, write_text_atomic


def test_atomic_writes_leave_only_the_file(tmp_path):
    write_text_atomic(tmp_path / "a.txt", "text")
    write_text_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin"]
    with pytest.raises(ValueError):  # NaN is not JSON: nothing is written
        write_json_atomic(tmp_path / "c.json", {"x": math.nan})
    assert not (tmp_path / "c.json").exists() and len(list(tmp_path.iterdir())) == 2


def test_read_utf8_drops_a_bom_and_names_a_bad_byte(tmp_path):
    (tmp_path / "bom.txt").write_bytes(b"\xef\xbb\xbfhello")
    assert read_utf8(tmp_path / "bom.txt", "file") == "hello"
    (tmp_path / "bad.txt").write_bytes(b"ok\xff")
    with pytest.raises(ModelFileError, match=r"bad.txt: expected a model in UTF-8 text, got byte 0xff"):
        read_utf8(tmp_path / "bad.txt", "model", ModelFileError)
    with pytest.raises(InputError, match="cannot read file"):
        read_utf8(tmp_path / "missing.txt", "file")


def test_jsonable_makes_strict_json():
    value = {1: (np.float64(1.5), np.int32(2), np.bool_(True)), "a": np.array([np.inf, 1.0]),
             "c": 1 + 2j}
    out = jsonable(value)
    assert out == {"1": [1.5, 2, True], "a": [None, 1.0], "c": [1.0, 2.0]}
    json.dumps(out, allow_nan=False)
