"""Strict JSON request bodies (service/json_bodies.py): a key given twice, nesting too deep
and an integer too long are ``JSONDecodeError`` at the place they are (the problem's line and
column); every other body parses as ``json.loads`` parses it."""

from __future__ import annotations

import json
import sys

import pytest

from service.examples import examples_dir
from service.json_bodies import loads
from service.problems import json_position


def _fault(text: str) -> json.JSONDecodeError:
    with pytest.raises(json.JSONDecodeError) as info:
        loads(text.encode())
    return info.value


def test_a_key_given_twice_is_refused_at_its_object() -> None:
    e = _fault('{"a": 1,\n "a": 2}')
    assert "'a' is given twice" in e.msg and e.pos == 0
    text = '{"x": [1, 2],\n  "pose": {"position": [0, 0, 0],\n    "position": [1, 0, 0]}}'
    e = _fault(text)
    assert e.pos == text.index('{"position"')  # the inner object's brace
    assert json_position(text, e.pos) == (2, 11)


def test_the_same_key_in_different_objects_and_escaped_keys_are_fine() -> None:
    text = '{"a": {"k": 1}, "b": {"k": 2}, "c": [{"k": 3}, {"k": 4}], "k\\u0041": 5, "kA2": 6}'
    assert loads(text) == json.loads(text)
    # the same key written two ways is the same key
    e = _fault('{"kA": 1, "k\\u0041": 2}')
    assert "'kA' is given twice" in e.msg


def test_nesting_too_deep_is_refused_at_its_deepest_bracket() -> None:
    text = '{"fingers": ' + "[" * 5000 + "]" * 5000 + "}"
    e = _fault(text)
    assert e.msg == "nested too deep (5001 levels)"
    assert e.pos == text.index("[") + 4999
    # brackets inside strings do not count
    ok = '{"s": "' + "[" * 5000 + '", "t": [[1]]}'
    assert loads(ok) == json.loads(ok)


def test_an_integer_too_long_is_refused_at_its_first_digit() -> None:
    limit = sys.get_int_max_str_digits()
    text = '{"mass": 1, "seed": ' + "7" * (limit + 1) + "}"
    e = _fault(text)
    assert e.pos == text.index("7") and str(limit) in e.msg
    ok = '{"s": "' + "7" * (limit + 1) + '", "n": ' + "7" * limit + "}"
    assert loads(ok) == json.loads(ok)


def test_valid_bodies_parse_as_json_loads_parses_them() -> None:
    files = sorted(examples_dir().glob("*.json"))
    assert files
    for f in files:
        raw = f.read_bytes()
        assert loads(raw) == json.loads(raw)
    bom = b"\xef\xbb\xbf" + b'{"a": [1, 2.5, null, true, "x"]}'
    assert loads(bom) == json.loads(bom)


def test_syntax_errors_and_other_encodings_keep_their_own_errors() -> None:
    text = '{"a": 1,, "b": 2}'
    e = _fault(text)
    with pytest.raises(json.JSONDecodeError) as plain:
        json.loads(text)
    assert (
        (e.msg, e.pos)
        == (plain.value.msg, plain.value.pos)
        == ("Expecting property name enclosed in double quotes", 8)
    )
    with pytest.raises(UnicodeDecodeError):  # FastAPI's own 400
        loads(b'{"a": "\xff\xfe"}')
