"""A real uvicorn server on a loopback port, for the service tests."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    def __init__(
        self, database: Path, cache: Path, samples: int = 2**16, log: Path | None = None
    ) -> None:
        self.log = log  # where the server's stderr goes (nowhere when None)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {
            **os.environ,
            "GRASP_SOCIETY_DATABASE": str(database),
            "GRASP_SOCIETY_CACHE_DIR": str(cache),
            "GRASP_SOCIETY_WORKSPACE_SAMPLES": str(samples),
        }
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> Server:
        err = subprocess.DEVNULL if self.log is None else self.log.open("ab")
        try:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "service.cli",
                    "serve",
                    "--port",
                    str(self.port),
                    "--log-level",
                    "warning",
                ],
                env=self.env,
                stdout=subprocess.DEVNULL,
                stderr=err,
            )
        finally:
            if not isinstance(err, int):
                err.close()  # the server has its own copy
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/healthz", timeout=1).status_code == 200:
                    return self
            except httpx.HTTPError:
                time.sleep(0.1)
        self.stop()
        raise RuntimeError("the server did not start")

    def stop(self, kill: bool = False) -> None:
        if self.proc is not None:
            (self.proc.kill if kill else self.proc.terminate)()
            self.proc.wait(timeout=30)
            self.proc = None
