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


# ------------------------------------------------------------------ bounded reads
def test_reads_stop_at_the_limit_and_say_so(tmp_path):
    from seds_casadi.core.fileio import read_bounded

    (tmp_path / "big.txt").write_bytes(b"x" * 2000)
    assert read_bounded(tmp_path / "big.txt", "file", limit=2000) == b"x" * 2000
    with pytest.raises(InputError, match=r"big\.txt: expected a file of at most 1999 bytes, got 2000 bytes"):
        read_bounded(tmp_path / "big.txt", "file", limit=1999)


def test_a_file_that_claims_size_zero_is_still_cut_off():
    from seds_casadi.core.fileio import read_bounded

    # /proc files report st_size 0 and can be long: the read itself is bounded
    with pytest.raises(InputError, match=r"/proc/self/maps: expected a file of at most 10 bytes, got more"):
        read_bounded("/proc/self/maps", "file", limit=10)


@pytest.mark.parametrize("path, what", [("/dev/zero", "a character device"), ("/", "a folder")])
def test_devices_and_folders_are_not_read(path, what):
    from seds_casadi.core.fileio import check_input_file

    with pytest.raises(InputError, match=f"expected a model file \\(a regular file\\), got {what}"):
        check_input_file(path, "model file")


@pytest.mark.parametrize("name, shown", [("a\x00b", r"'\\x00' at position 1"),
                                         ("a\nb", r"'\\n' at position 1"),
                                         ("\x7fz", r"'\\x7f' at position 0")])
def test_control_characters_in_paths_are_refused_by_name(name, shown):
    from seds_casadi.core.fileio import check_input_file, path_problem

    assert path_problem(name) is not None and path_problem("ok name é.json") is None
    with pytest.raises(InputError, match=f"expected a path without control characters, got a control "
                                         f"character {shown}"):
        check_input_file(name, "csv file")


def test_every_kind_read_has_a_limit():
    from seds_casadi.core.fileio import READ_LIMITS, read_limit

    assert read_limit("problem file") == 1 << 20 and read_limit("anything else") >= 1 << 20
    assert all(limit >= 1 << 20 for limit in READ_LIMITS.values())
