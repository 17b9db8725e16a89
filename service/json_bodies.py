"""JSON request bodies parsed strictly, each fault a 422 problem that says where and what.

FastAPI turns a ``json.JSONDecodeError`` from ``Request.json`` into its ``json_invalid``
error (line and column in the problem, ``problems._invalid_param``) and anything else into
a bare 400. Three faults Python's parser lets through or raises otherwise are turned into
``JSONDecodeError`` at the place they are:

* a key given twice in one object (the parser keeps the last: a request meaning two
  things would be planned as one of them), at the object's opening brace;
* nesting deeper than the parser recurses (``RecursionError``), at the first bracket of
  the deepest level;
* an integer of more digits than Python converts (``ValueError``), at its first digit.

The routers use ``StrictJSONRoute``; the fast C parser does the work, the slow locating
passes run only on a fault.
"""

from __future__ import annotations

import contextlib
import json
import re
import sys
from collections.abc import Callable, Coroutine
from json.decoder import JSONObject  # type: ignore[attr-defined]
from json.scanner import py_make_scanner  # type: ignore[attr-defined]
from typing import Any

from fastapi import Request, Response
from fastapi.routing import APIRoute

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.S)


class DuplicateKeyError(ValueError):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise DuplicateKeyError(key)
        out[key] = value
    return out


def loads(body: bytes | str) -> Any:
    """``json.loads`` of a request body, its three faults as ``json.JSONDecodeError``."""
    try:
        return json.loads(body, object_pairs_hook=_unique)
    except DuplicateKeyError as e:
        text = _text(body)
        raise json.JSONDecodeError(
            f"the key {e.key!r} is given twice in one object", text, _twice(text)
        ) from None
    except RecursionError:
        text = _text(body)
        depth, pos = _deepest(text)
        raise json.JSONDecodeError(f"nested too deep ({depth} levels)", text, pos) from None
    except ValueError as e:
        if isinstance(e, json.JSONDecodeError):
            raise
        text = _text(body)
        at = _long_integer(text)
        if at is None:
            raise  # not one of the three (a body not UTF-8): FastAPI's own answer
        limit = sys.get_int_max_str_digits()
        raise json.JSONDecodeError(f"an integer of more than {limit} digits", text, at) from None


def _text(body: bytes | str) -> str:
    return body.decode("utf-8-sig", "replace") if isinstance(body, bytes) else body


def _twice(text: str) -> int:
    """The opening brace of the first object (the innermost first) holding a key twice."""
    found: list[int] = []

    def parse_object(s_and_end: tuple[str, int], *args: Any) -> tuple[Any, int]:
        pairs, end = JSONObject(s_and_end, *args)
        keys = [k for k, _ in pairs]
        if len(set(keys)) < len(keys) and not found:
            found.append(s_and_end[1] - 1)
        return pairs, end

    decoder = json.JSONDecoder(object_pairs_hook=list)
    decoder.parse_object = parse_object  # type: ignore[attr-defined]
    decoder.scan_once = py_make_scanner(decoder)  # type: ignore[attr-defined]
    with contextlib.suppress(ValueError, RecursionError):
        decoder.decode(text)
    return found[0] if found else 0


def _deepest(text: str) -> tuple[int, int]:
    """The deepest nesting (outside strings) and the bracket that first opens it."""
    blanked = _STRING.sub(lambda m: " " * len(m.group()), text)
    depth, deepest, pos = 0, 0, 0
    for m in re.finditer(r"[\[\]{}]", blanked):
        depth += 1 if m.group() in "[{" else -1
        if depth > deepest:
            deepest, pos = depth, m.start()
    return deepest, pos


def _long_integer(text: str) -> int | None:
    """The first digit of the first number (outside strings) with more digits than Python
    converts, or None."""
    blanked = _STRING.sub(lambda m: " " * len(m.group()), text)
    limit = sys.get_int_max_str_digits()
    for m in re.finditer(r"\d+", blanked):
        if len(m.group()) > limit:
            return m.start()
    return None


class StrictJSONRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            self._json = loads(await self.body())
        return self._json


class StrictJSONRoute(APIRoute):
    """A route whose JSON body is parsed by ``loads``."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def strict(request: Request) -> Response:
            return await handler(StrictJSONRequest(request.scope, request.receive))

        return strict
