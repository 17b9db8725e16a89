"""The service's limits: the request body size, counted on the stream (Content-Length is
not trusted: the body is read up to the limit before the app sees it; one byte more and the
answer is 413), and what a hand upload may take (``UploadLimits``)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from robot_models.hand_limits import HandLimits


@dataclass(frozen=True)
class UploadLimits:
    """What ``POST /v1/models/hands`` takes. A URDF over ``urdf_bytes`` is a 413 (the body
    limit, GRASP_SOCIETY_MAX_BODY_BYTES, 1 MB by default, comes first); a hand beyond
    ``hand`` a 422 naming the limit; past the quota (``hands`` uploaded hands, or
    ``disk_bytes`` of their files) a 409 until one is deleted. An accepted hand is built in
    a worker process of at most ``build_memory_bytes`` more memory than it starts with and
    ``build_seconds``; beyond ``waiting`` uploads queued behind the one building, 503."""

    urdf_bytes: int = 500_000
    hands: int = 16  # GRASP_SOCIETY_MAX_UPLOADED_HANDS
    disk_bytes: int = 8_000_000  # GRASP_SOCIETY_MAX_UPLOADS_BYTES
    build_seconds: float = 20.0  # [s] wall clock (CPU: the same, by setrlimit)
    build_memory_bytes: int = 512 * 2**20
    waiting: int = 4
    hand: HandLimits = field(default_factory=HandLimits)


def upload_limits() -> UploadLimits:
    """The defaults, with the quota from the environment where it is set."""
    limits = UploadLimits()
    env = os.environ
    if "GRASP_SOCIETY_MAX_UPLOADED_HANDS" in env:
        limits = replace(limits, hands=int(env["GRASP_SOCIETY_MAX_UPLOADED_HANDS"]))
    if "GRASP_SOCIETY_MAX_UPLOADS_BYTES" in env:
        limits = replace(limits, disk_bytes=int(env["GRASP_SOCIETY_MAX_UPLOADS_BYTES"]))
    return limits


class BodyLimit:
    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._too_large(send)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _too_large(self, send: Send) -> None:
        payload = json.dumps(
            {
                "type": "about:blank",
                "title": "Body too large",
                "status": 413,
                "detail": f"the request body exceeds {self.max_bytes} bytes",
            }
        )
        data = payload.encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/problem+json"),
                    (b"content-length", str(len(data)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": data})
