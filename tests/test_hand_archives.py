"""Hands with meshes (issue 17): the Allegro hand of example-robot-data uploads as an archive
as it is and plans; hostile archives are refused as problems (422/413) with nothing kept
and little server memory; a mesh collision shape keeps the clearance a primitive does; the
CLI plans with a hand from files."""

from __future__ import annotations

import io
import json
import stat
import struct
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path
from types import SimpleNamespace

import httpx
import numpy as np
import pytest

from robot_models.hand import Hand
from robot_models.spec import HandSpec, example_robot_data_dir
from service.examples import examples_dir
from tests.server import Server
from tests.test_hostile_inputs import hand_urdf, refused, rss_mb, spec

ERD = example_robot_data_dir()
ALLEGRO = ERD / "allegro_hand_description"
SAMPLES, RESOLUTION = 1024, 0.02  # coarse workspace models: quick to build


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    return tmp_path_factory.mktemp("archives")


@pytest.fixture(scope="module")
def server(folders):
    s = Server(folders / "plans.sqlite3", folders / "cache", SAMPLES)
    s.env["GRASP_SOCIETY_UPLOADS_DIR"] = str(folders / "uploads")
    s.env["GRASP_SOCIETY_WORKSPACE_RESOLUTION"] = str(RESOLUTION)
    s.start()
    s.uploads = folders / "uploads"  # type: ignore[attr-defined]
    yield s
    s.stop()


def allegro_spec(name: str) -> dict:
    """The bundled allegro.toml as an upload's spec (the URDF named inside the archive)."""
    doc = tomllib.loads((Path("robot_models/specs/allegro.toml")).read_text())
    doc = {k: v for k, v in doc.items() if k not in ("kind", "urdf")}
    return {**doc, "name": name, "urdf": "allegro_hand_description/urdf/allegro_right_hand.urdf"}


def zipped(members: dict[str, bytes], links: tuple[str, ...] = ()) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(zipfile.ZipInfo(name), data, zipfile.ZIP_DEFLATED)
        for name in links:
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            z.writestr(info, b"/etc/passwd")
    return buf.getvalue()


def tgz(members: dict[str, bytes], links: tuple[str, ...] = ()) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as t:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            t.addfile(info, io.BytesIO(data))
        for name in links:
            info = tarfile.TarInfo(name)
            info.type, info.linkname = tarfile.SYMTYPE, "/etc/passwd"
            t.addfile(info)
    return buf.getvalue()


def allegro_zip() -> bytes:
    """example-robot-data's allegro_hand_description folder, zipped as it is."""
    return zipped(
        {
            str(p.relative_to(ALLEGRO.parent)): p.read_bytes()
            for p in sorted(ALLEGRO.rglob("*"))
            if p.is_file()
        }
    )


def box_stl(size: tuple[float, float, float], centre: tuple[float, float, float]) -> bytes:
    """A binary STL of a box (12 triangles)."""
    h, c = np.asarray(size) / 2, np.asarray(centre)
    corner = [c + h * np.array([sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, cc, d in quads for t in ((a, b, cc), (a, cc, d))]
    out = bytearray(b"\0" * 80 + struct.pack("<I", len(tris)))
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0)
        for i in t:
            out += struct.pack("<3f", *corner[i])
        out += b"\0\0"
    return bytes(out)


PALM_BOX = '<box size="0.03 0.09 0.1"/>'


def mesh_hand(reference: str = "meshes/palm.stl") -> str:
    """The one-finger test hand with its palm box as a mesh."""
    return hand_urdf(1, 4).replace(PALM_BOX, f'<mesh filename="{reference}"/>')


def post(server, archive: bytes, spec_doc: dict, filename: str = "h.zip") -> httpx.Response:
    return httpx.post(
        server.url + "/v1/models/hands",
        files={"archive": (filename, archive)},
        data={"spec": json.dumps(spec_doc)},
        timeout=120,
    )


def test_the_allegro_archive_uploads_lists_plans_and_is_deleted(server) -> None:
    """The Allegro folder zipped as it is uploads (201) with the fingers and joints the
    bundled allegro has, is listed, plans the allegro_sphere example under its new name,
    and DELETE removes its folder."""
    r = post(server, allegro_zip(), allegro_spec("allegro_zip"))
    assert r.status_code == 201, r.text
    bundled = httpx.get(server.url + "/v1/models/hands/allegro", timeout=60).json()
    listed = {h["name"]: h for h in httpx.get(server.url + "/v1/models/hands", timeout=60).json()}
    got = listed["allegro_zip"]
    assert got["source"] == "uploaded" and got["available"]
    assert {f["name"]: f["joints"] for f in got["fingers"]} == {
        f["name"]: f["joints"] for f in bundled["fingers"]
    }
    assert (
        server.uploads / "allegro_zip" / "allegro_hand_description/meshes/base_link.STL"
    ).is_file()
    assert not list(server.uploads.glob(".incoming-*"))
    doc = json.loads((examples_dir() / "allegro_sphere.json").read_text())
    doc["hand"] = "allegro_zip"
    doc["options"] = {"max_iterations": 3}
    p = httpx.post(server.url + "/v1/plans", json=doc, timeout=300)
    assert p.status_code == 201, p.text
    assert p.json()["hand"] == "allegro_zip" and p.json()["hand_pose"] is not None
    assert httpx.delete(server.url + "/v1/models/hands/allegro_zip").status_code == 204
    assert not (server.uploads / "allegro_zip").exists()
    assert not (server.uploads / "allegro_zip.json").exists()
    refused(httpx.get(server.url + "/v1/models/hands/allegro_zip"), 404)


def _bomb(declared: int) -> bytes:
    """A zip whose one member declares ``declared`` bytes and inflates to 40 MB."""
    data = bytearray(zipped({"hand.urdf": b"\0" * 40_000_000}))
    for sig, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        at = data.find(sig)
        data[at + offset : at + offset + 4] = struct.pack("<I", declared)
    return bytes(data)


def stl_of_faces(n: int) -> bytes:
    """A binary STL of ``n`` (degenerate) triangles."""
    return b"\0" * 80 + struct.pack("<I", n) + b"\0" * 50 * n


GOOD = hand_urdf(1, 4).encode()
HOSTILE = {  # label: (archive, status, words the detail names)
    "a member ../x": (zipped({"hand.urdf": GOOD, "../x": b"x"}), 422, "leaves the archive"),
    "an absolute member": (zipped({"hand.urdf": GOOD, "/etc/x": b"x"}), 422, "absolute"),
    "a symlink member": (zipped({"hand.urdf": GOOD}, links=("link",)), 422, "symlink"),
    "a tar symlink member": (tgz({"hand.urdf": GOOD}, links=("link",)), 422, "not a plain"),
    "a member declaring small, inflating big": (_bomb(1000), 422, "damaged"),
    "a 100 MB member": (zipped({"hand.urdf": b"\0" * 100_000_000}), 413, "declares"),
    "a 100 MB tar.gz member": (tgz({"hand.urdf": b"\0" * 100_000_000}), 413, "inflates"),
    "too many members": (zipped({f"m{i}": b"" for i in range(300)}), 422, "members"),
    "a mesh reference escaping": (
        zipped({"hand.urdf": mesh_hand("../../outside.stl").encode()}),
        422,
        "leaves the archive",
    ),
    "a URL reference": (
        zipped({"hand.urdf": mesh_hand("http://example.com/p.stl").encode()}),
        422,
        "URL",
    ),
    "an absolute reference": (
        zipped({"hand.urdf": mesh_hand("/etc/p.stl").encode()}),
        422,
        "absolute",
    ),
    "a DTD in the URDF": (
        zipped({"hand.urdf": b'<!DOCTYPE r [<!ENTITY a "b">]>' + GOOD.split(b"?>", 1)[1]}),
        422,
        "DTD",
    ),
    "a mesh over its face limit": (
        zipped({"hand.urdf": mesh_hand().encode(), "meshes/palm.stl": stl_of_faces(60_000)}),
        422,
        "'faces'",
    ),
    "neither zip nor tar.gz": (b"not an archive", 422, "neither"),
}


@pytest.mark.parametrize("label", list(HOSTILE))
def test_hostile_archives_are_refused(server, label) -> None:
    """Each a problem naming what is wrong, nothing kept in the uploads folder, and under
    50 MB of server memory growth."""
    archive, status, words = HOSTILE[label]
    before = rss_mb(server.proc.pid)
    p = refused(post(server, archive, spec(f"h_{abs(hash(label)) % 10**6}", 1)), status)
    assert words in p["detail"], (label, p)
    assert rss_mb(server.proc.pid) - before < 50, label
    left = [p.name for p in server.uploads.iterdir()] if server.uploads.exists() else []
    assert [n for n in left if n.startswith("h_") or n.startswith(".incoming")] == []


def test_a_tar_gz_hand_with_a_mesh_uploads(server) -> None:
    """A tar.gz of a hand whose palm is an STL mesh uploads (201) and is deleted (204)."""
    archive = tgz(
        {
            "hand/hand.urdf": mesh_hand("../meshes/palm.stl").encode(),
            "meshes/palm.stl": box_stl((0.03, 0.09, 0.1), (-0.015, 0, 0)),
        }
    )
    r = post(server, archive, spec("tar_hand", 1), "h.tar.gz")
    assert r.status_code == 201, r.text
    assert httpx.delete(server.url + "/v1/models/hands/tar_hand").status_code == 204


def test_a_mesh_collision_shape_keeps_the_clearance_of_its_primitive(tmp_path) -> None:
    """The palm as a box primitive and as the same box in an STL: the clearance to a sphere
    0.1 m behind the palm is the analytic 0.1 - 0.03 - 0.02 m for both."""
    from robot_models.surfaces import Sphere
    from solvers.society.clearance import HandClearance

    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes/palm.stl").write_bytes(box_stl((0.03, 0.09, 0.1), (0, 0, 0)))
    (tmp_path / "mesh.urdf").write_text(mesh_hand())
    (tmp_path / "box.urdf").write_text(hand_urdf(1, 4))
    s = HandSpec("h", "x", "palm", ())
    pose = np.eye(4)
    pose[0, 3] = -0.1
    state = SimpleNamespace(T_world_palm=np.eye(4), joints={}, surface=Sphere(0.02, pose), sites=[])
    for urdf in ("box.urdf", "mesh.urdf"):
        hand = Hand.from_urdf_file(tmp_path / urdf, s)
        palm = HandClearance(hand).clearances(state)["palm"]  # type: ignore[arg-type]
        assert palm == pytest.approx(0.05, abs=1e-6), urdf


def test_the_cli_plans_with_a_hand_from_files(server, tmp_path, capsys) -> None:
    """plan --hand-urdf/--hand-spec/--package-dir plans allegro_sphere with example-robot-
    data's URDF (package:// meshes); a URDF with a DTD is bad input (exit 2)."""
    spec_doc = allegro_spec("allegro_zip")  # the uploaded one's name, digest: its models
    spec_doc.pop("urdf")
    (tmp_path / "spec.json").write_text(json.dumps(spec_doc))
    doc = json.loads((examples_dir() / "allegro_sphere.json").read_text())
    doc["options"] = {"max_iterations": 3}
    (tmp_path / "req.json").write_text(json.dumps(doc))
    env = {
        **server.env,
        "GRASP_SOCIETY_WORKSPACE_RESOLUTION": str(RESOLUTION),
    }  # the server's cache: the uploaded allegro's workspace models are this hand's too
    urdf = ALLEGRO / "urdf/allegro_right_hand.urdf"
    base = [sys.executable, "-m", "service.cli", "plan", str(tmp_path / "req.json")]
    files = ["--hand-spec", str(tmp_path / "spec.json"), "--package-dir", str(ERD.parent.parent)]
    r = subprocess.run(
        [*base, "--hand-urdf", str(urdf), *files], env=env, capture_output=True, timeout=300
    )
    assert r.returncode in (0, 1), r.stderr.decode()
    plan = json.loads(r.stdout)
    assert plan["hand"] == "allegro_zip" and plan["hand_pose"] is not None
    bad = tmp_path / "dtd.urdf"
    bad.write_text('<!DOCTYPE r [<!ENTITY a "b">]>' + urdf.read_text().split("?>", 1)[-1])
    from service.cli import main  # refused before any planning: in this process

    assert main([*base[3:], "--hand-urdf", str(bad), *files]) == 2
    assert "DTD" in capsys.readouterr().err
