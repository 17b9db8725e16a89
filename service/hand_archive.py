"""An uploaded hand archive (zip, or tar.gz), read under caps before anything is written.

Refused, each as a problem naming what is wrong: an archive that is not a zip or tar.gz, or
is damaged (422); more than ``members`` entries (422); a member named by an absolute path,
a drive, ``..``, a backslash or a control character, or twice (422); a member that is not
a plain file or folder (symlinks, hard links, devices, fifos: 422); an encrypted member, or
one compressed other than stored or deflated (422); a member over ``member_bytes`` or all
of them over ``total_bytes`` (413), by the sizes they declare and again by the bytes they
inflate to (a zip member whose data inflates past its declared size fails its CRC: 422;
a tar.gz is inflated in bounded steps, never past ``total_bytes``).
"""

from __future__ import annotations

import io
import stat
import tarfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import PurePosixPath

from service.problems import ProblemError


@dataclass(frozen=True)
class ArchiveLimits:
    archive_bytes: int = 900_000  # compressed (under the 1 MB request body limit)
    total_bytes: int = 8_000_000  # all members, inflated
    member_bytes: int = 4_000_000  # one member, inflated
    members: int = 256  # files and folders
    name_chars: int = 255
    depth: int = 16


def _refuse(detail: str, status: int = 422) -> ProblemError:
    title = "Archive too large" if status == 413 else "Invalid archive"
    return ProblemError(status, title, detail, "/problems/invalid-archive")


def _check_name(name: str, limits: ArchiveLimits) -> str:
    shown = repr(name[:120])
    if not name or len(name) > limits.name_chars or "\\" in name or any(ord(c) < 32 for c in name):
        raise _refuse(f"archive member {shown}: not a plain relative name")
    path = PurePosixPath(name)
    if name.startswith("/") or (len(name) > 1 and name[1] == ":"):
        raise _refuse(f"archive member {shown} is an absolute path")
    if ".." in path.parts:
        raise _refuse(f"archive member {shown} leaves the archive ('..')")
    if len(path.parts) > limits.depth:
        raise _refuse(f"archive member {shown} is nested deeper than {limits.depth}")
    return str(path)  # "a/./b/" -> "a/b"


class HandArchive:
    """The plain files of an archive by name (folders dropped) and their declared sizes."""

    def __init__(self, data: bytes, limits: ArchiveLimits | None = None) -> None:
        self.limits = limits or ArchiveLimits()
        if len(data) > self.limits.archive_bytes:
            raise _refuse(f"the archive exceeds {self.limits.archive_bytes} bytes", 413)
        self._zip: zipfile.ZipFile | None = None
        self._tar: tarfile.TarFile | None = None
        self.sizes: dict[str, int] = {}
        if data[:4] == b"PK\x03\x04" or data[:4] == b"PK\x05\x06":
            self._open_zip(data)
        elif data[:2] == b"\x1f\x8b":
            self._open_tar(self._inflate(data))
        else:
            raise _refuse("the archive is neither a zip nor a tar.gz")

    def _add(self, name: str, size: int, folder: bool) -> None:
        limits = self.limits
        if len(self.sizes) >= limits.members:
            raise _refuse(f"the archive has more than {limits.members} members")
        path = _check_name(name, limits)
        if folder:
            return
        if path.casefold() in {p.casefold() for p in self.sizes}:
            raise _refuse(f"archive member {path[:120]!r} appears twice")
        if size > limits.member_bytes:
            raise _refuse(
                f"archive member {path[:120]!r} declares {size} bytes, at most "
                f"{limits.member_bytes}",
                413,
            )
        self.sizes[path] = size
        total = sum(self.sizes.values())
        if total > limits.total_bytes:
            raise _refuse(
                f"the archive's members declare more than {limits.total_bytes} bytes", 413
            )

    def _open_zip(self, data: bytes) -> None:
        try:
            self._zip = zipfile.ZipFile(io.BytesIO(data))
            infos = self._zip.infolist()
        except (zipfile.BadZipFile, ValueError, OSError) as exc:
            raise _refuse(f"the zip archive cannot be read: {exc}") from None
        if len(infos) > self.limits.members:
            raise _refuse(f"the archive has more than {self.limits.members} members")
        self._names: dict[str, zipfile.ZipInfo] = {}
        for info in infos:
            mode = info.external_attr >> 16
            kind = stat.S_IFMT(mode)
            if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
                raise _refuse(
                    f"archive member {info.filename[:120]!r} is not a plain file "
                    "(a symlink or a device)"
                )
            if info.flag_bits & 0x1:
                raise _refuse(f"archive member {info.filename[:120]!r} is encrypted")
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise _refuse(
                    f"archive member {info.filename[:120]!r}: only stored or deflated members"
                )
            self._add(info.filename, info.file_size, info.is_dir())
            if not info.is_dir():
                self._names[_check_name(info.filename, self.limits)] = info

    def _inflate(self, data: bytes) -> bytes:
        """The gzip stream inflated in steps, never past total_bytes plus tar headers."""
        most = self.limits.total_bytes + 512 * (2 * self.limits.members + 4)
        d = zlib.decompressobj(wbits=31)
        out = bytearray()
        try:
            chunk = d.decompress(data, 2**20)
            while True:
                out += chunk
                if len(out) > most:
                    raise _refuse(f"the archive inflates past {self.limits.total_bytes} bytes", 413)
                if not d.unconsumed_tail:
                    break
                chunk = d.decompress(d.unconsumed_tail, 2**20)
            out += d.flush()
        except zlib.error as exc:
            raise _refuse(f"the tar.gz archive cannot be read: {exc}") from None
        return bytes(out)

    def _open_tar(self, raw: bytes) -> None:
        try:
            self._tar = tarfile.open(fileobj=io.BytesIO(raw), mode="r:")  # noqa: SIM115 (in memory)
            self._members: dict[str, tarfile.TarInfo] = {}
            while (info := self._tar.next()) is not None:
                if not (info.isfile() or info.isdir()):
                    raise _refuse(
                        f"archive member {info.name[:120]!r} is not a plain file "
                        "(a link or a device)"
                    )
                self._add(info.name, info.size, info.isdir())
                if info.isfile():
                    self._members[_check_name(info.name, self.limits)] = info
        except tarfile.TarError as exc:
            raise _refuse(f"the tar archive cannot be read: {exc}") from None

    def read(self, name: str) -> bytes:
        """The member's bytes, counted while inflating (at most its declared size)."""
        declared = self.sizes[name]
        try:
            if self._zip is not None:
                fh = self._zip.open(self._names[name])
            else:
                got = self._tar.extractfile(self._members[name]) if self._tar else None
                if got is None:
                    raise _refuse(f"archive member {name[:120]!r} cannot be read")
                fh = got
            with fh:
                data = fh.read(declared + 1)
        except (zipfile.BadZipFile, tarfile.TarError, zlib.error, OSError) as exc:
            raise _refuse(f"archive member {name[:120]!r} is damaged: {exc}") from None
        if len(data) != declared:
            raise _refuse(f"archive member {name[:120]!r} is not the size it declares")
        return data
