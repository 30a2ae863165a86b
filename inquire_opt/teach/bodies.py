"""Request bodies read as a study app must: bounded while they arrive, and JSON no deeper than an
answer can be (a 413 or a 400 before the body is held or parsed whole)."""

from __future__ import annotations

import json
from typing import Any

from starlette.requests import Request

from inquire_opt.teach.answers import AnswerError

__all__ = ["MAX_BODY", "MAX_DEPTH", "bounded_body", "json_body", "json_depth"]

#: the largest answer body (bytes)
MAX_BODY = 64 * 1024
#: the deepest nesting of arrays and objects an answer may have (a demonstration's controls: 2)
MAX_DEPTH = 8


async def bounded_body(request: Request, limit: int = MAX_BODY) -> bytes:
    """The request body, read no further than ``limit`` bytes (a larger one is a 413 while it
    arrives, never held whole in memory)."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise AnswerError(413, "the answer is too large")
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise AnswerError(413, "the answer is too large")
        chunks.append(chunk)
    return b"".join(chunks)


def json_depth(raw: bytes) -> int:
    """The deepest nesting of arrays and objects in the JSON text ``raw`` (strings skipped)."""
    depth = deepest = 0
    in_string = escaped = False
    for byte in raw:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:  # quote
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):  # [ {
            depth += 1
            deepest = max(deepest, depth)
        elif byte in (0x5D, 0x7D):
            depth -= 1
    return deepest


async def json_body(request: Request) -> Any:
    raw = await bounded_body(request)
    if json_depth(raw) > MAX_DEPTH:
        raise AnswerError(400, f"the answer is nested deeper than {MAX_DEPTH} levels")
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise AnswerError(400, "the body is not valid JSON") from None
