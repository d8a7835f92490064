"""The model zoo: file:// and local-HTTP downloads, sha256 checks, the cache, bad manifests."""

from __future__ import annotations

import http.server
import json
import re
import shutil
import threading
from pathlib import Path

import pytest

from fcbv import zoo


def write_manifest(root: Path, url: str, payload: bytes, sha256: str | None = None) -> Path:
    entry = zoo.file_entry(root / "model.bin") if sha256 is None else None
    files = [{"name": "model.bin", "url": url, "sha256": sha256 or entry["sha256"], "size": len(payload)}]
    manifest = {"models": [{"name": "tiny", "version": "1", "description": "test", "files": files,
                            "config": "configs/x.yaml", "metrics": {"steps80": 3.0}}]}
    path = root / "manifest.json"
    path.write_text(json.dumps(manifest))
    return path


class ZooServer(http.server.ThreadingHTTPServer):
    """A loopback HTTP server over a folder that honours ``Range`` (206) and records each
    request's path, ``Range`` header and body bytes sent. ``cut`` responses in a row send half
    their body, having promised all of it, then hang up; ``ignore_range`` answers every request
    with the whole file (200), as a server without Range support does."""

    def __init__(self, root: Path) -> None:
        self.root, self.cut, self.ignore_range, self.log = root, 0, False, []
        super().__init__(("127.0.0.1", 0), ZooHandler)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}"

    @property
    def sent(self) -> int:
        return sum(r["sent"] for r in self.log)


class ZooHandler(http.server.BaseHTTPRequestHandler):
    server: ZooServer

    def do_GET(self) -> None:
        path = self.server.root / self.path.lstrip("/")
        record = {"path": self.path, "range": self.headers.get("Range"), "sent": 0}
        self.server.log.append(record)
        if not path.is_file():
            self.send_error(404)
            return
        data, start = path.read_bytes(), 0
        match = re.fullmatch(r"bytes=(\d+)-", record["range"] or "")
        if match and not self.server.ignore_range:
            start = int(match.group(1))
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.server.cut > 0:  # promise the whole body, send half, hang up
            self.server.cut -= 1
            body = body[: len(body) // 2]
            self.close_connection = True
        # counted before the write: the client can read the last byte, and the test go on,
        # before write() returns in this thread
        record["sent"] = len(body)
        self.wfile.write(body)

    def log_message(self, *args) -> None:
        pass


@pytest.fixture(autouse=True)
def no_retry_wait(monkeypatch) -> None:
    """Retries follow at once (a real download waits a little between attempts)."""
    import fcbv.zoo.fetch

    monkeypatch.setattr(fcbv.zoo.fetch, "RETRY_WAIT_S", 0.0)


@pytest.fixture()
def server(tmp_path: Path):
    """A :class:`ZooServer` over tmp_path/www on 127.0.0.1 (port 0: any free one)."""
    www = tmp_path / "www"
    www.mkdir()
    httpd = ZooServer(www)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield httpd
    httpd.shutdown()
    httpd.server_close()


def cached_files(cache: Path) -> list[str]:
    """Every file under a cache folder, relative to it."""
    return sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file()) if cache.exists() else []


def test_download_from_a_relative_file_url_is_verified_and_cached(tmp_path: Path) -> None:
    payload = b"weights" * 100
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, "model.bin", payload)  # relative to the manifest: file://
    cache = tmp_path / "cache"
    files = zoo.download("tiny", manifest, cache)
    assert files["model.bin"].read_bytes() == payload
    assert files["model.bin"] == cache / "models" / "tiny" / "1" / "model.bin"
    entry = zoo.get_entry("tiny", manifest)
    assert entry.metrics == {"steps80": 3.0} and entry.files[0].url.startswith("file://")
    (tmp_path / "model.bin").unlink()  # reused from the cache: the source is no longer needed
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload


def test_download_over_http_and_reuse_from_the_cache(server, tmp_path: Path) -> None:
    payload = b"onnx" * 1000
    (server.root / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{server.url}/model.bin", payload)
    cache = tmp_path / "cache"
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert len(server.log) == 1 and cached_files(cache) == ["models/tiny/1/model.bin"]


def test_a_tampered_file_is_rejected_and_never_reaches_the_cache(server, tmp_path: Path) -> None:
    good = b"good weights"
    (tmp_path / "model.bin").write_bytes(good)
    manifest = write_manifest(tmp_path, f"{server.url}/model.bin", good)
    (server.root / "model.bin").write_bytes(b"evil weights")  # same size, other bytes
    cache = tmp_path / "cache"
    with pytest.raises(zoo.ZooError, match="rejected, the download does not match") as error:
        zoo.download("tiny", manifest, cache)
    assert zoo.file_entry(tmp_path / "model.bin")["sha256"] in str(error.value)  # both hashes named
    assert cached_files(cache) == []
    (server.root / "model.bin").write_bytes(b"evil weights, and more of them")  # longer than the manifest says
    with pytest.raises(zoo.ZooError, match="rejected, the server sent more than the manifest's 12 bytes"):
        zoo.download("tiny", manifest, cache)
    assert cached_files(cache) == []


def test_an_interrupted_download_leaves_no_partial_file(server, tmp_path: Path) -> None:
    payload = b"x" * 200_000
    (server.root / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{server.url}/model.bin", payload)
    server.cut = 100  # every response
    cache = tmp_path / "cache"
    with pytest.raises(zoo.ZooError, match="tiny/model.bin .*interrupted 3 times.*resumes from there"):
        zoo.download("tiny", manifest, cache)
    folder = cache / "models" / "tiny" / "1"
    assert not folder.exists() or not any(folder.iterdir())
    assert [p.split("/")[0] for p in cached_files(cache)] == ["downloads"]  # only the resumable bytes


def test_an_interrupted_download_resumes_with_http_range(server, tmp_path: Path) -> None:
    payload = bytes(range(256)) * 800  # 204,800 bytes
    (server.root / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{server.url}/model.bin", payload)
    server.cut = 1  # the first response stops half-way
    cache = tmp_path / "cache"
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert [r["range"] for r in server.log] == [None, f"bytes={len(payload) // 2}-"]
    assert server.sent == len(payload)  # nothing sent twice
    assert cached_files(cache) == ["models/tiny/1/model.bin"]


def test_a_download_interrupted_for_good_resumes_on_the_next_call(server, tmp_path: Path) -> None:
    payload = bytes(range(256)) * 800
    (server.root / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{server.url}/model.bin", payload)
    cache = tmp_path / "cache"
    server.cut = 3  # every attempt of the first call
    with pytest.raises(zoo.ZooError, match="interrupted 3 times"):
        zoo.download("tiny", manifest, cache)
    assert not (cache / "models" / "tiny" / "1" / "model.bin").exists()
    kept = len(payload) // 2 + len(payload) // 4 + len(payload) // 8  # half of what was left, three times
    assert server.sent == kept
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert server.log[-1]["range"] == f"bytes={kept}-" and server.sent == len(payload)
    assert cached_files(cache) == ["models/tiny/1/model.bin"]


def test_a_server_without_range_support_sends_the_file_again(server, tmp_path: Path) -> None:
    payload = b"r" * 100_000
    (server.root / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{server.url}/model.bin", payload)
    server.cut, server.ignore_range = 1, True
    cache = tmp_path / "cache"
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert server.log[1]["range"] == f"bytes={len(payload) // 2}-" and server.sent == len(payload) // 2 + len(payload)
    assert cached_files(cache) == ["models/tiny/1/model.bin"]


def versioned_zoo(root: Path, payloads: dict[str, bytes], base_url: str | None = None) -> Path:
    """A manifest (root/zoo/manifest.json) with one ``tiny`` entry per version, in the given order,
    whose file URLs are relative (``tiny/VERSION/model.bin``); the files go into root/www."""
    files_root = root / "www"
    models = []
    for version, payload in payloads.items():
        path = files_root / "tiny" / version / "model.bin"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(payload)
        models.append({"name": "tiny", "version": version, "description": f"version {version}",
                       "files": [zoo.file_entry(path, url=f"tiny/{version}/model.bin")]})
    manifest = root / "zoo" / "manifest.json"
    manifest.parent.mkdir(parents=True, exist_ok=True)
    manifest.write_text(json.dumps({"models": models, **({"base_url": base_url} if base_url else {})}))
    return manifest


def test_versions_side_by_side_default_to_the_newest(tmp_path: Path) -> None:
    manifest = versioned_zoo(tmp_path, {"2": b"two", "10": b"ten", "9": b"nine"}, base_url="../www")
    cache = tmp_path / "cache"
    assert [e.version for e in zoo.list_models(manifest)] == ["10", "9", "2"] == zoo.versions("tiny", manifest)
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == b"ten"
    assert zoo.download("tiny", manifest, cache, version="2")["model.bin"].read_bytes() == b"two"
    assert zoo.onnx_folder.__kwdefaults__["version"] is None and zoo.load.__kwdefaults__["version"] is None
    assert cached_files(cache) == ["models/tiny/10/model.bin", "models/tiny/2/model.bin"]
    with pytest.raises(zoo.ZooError, match="tiny has no version '3'; versions: 10, 9, 2"):
        zoo.download("tiny", manifest, cache, version="3")
    assert zoo.version_key("1.10") > zoo.version_key("1.9") > zoo.version_key("1")
    data = json.loads(manifest.read_text())
    data["models"].append(data["models"][0])
    manifest.write_text(json.dumps(data))
    with pytest.raises(zoo.ZooError, match="tiny v2 is listed twice"):
        zoo.list_models(manifest)


def test_relative_urls_follow_the_base_url(server, tmp_path: Path, monkeypatch) -> None:
    mirror = tmp_path / "mirror"
    manifest = versioned_zoo(tmp_path, {"1": b"one"})  # files in tmp_path/www, not beside the manifest
    cache = tmp_path / "cache"
    with pytest.raises(zoo.ZooError, match="no such file"):  # the manifest's folder by default
        zoo.download("tiny", manifest, cache)
    monkeypatch.setenv("FCBV_ZOO_URL", server.url)  # the server serves tmp_path/www  # an https host works the same
    assert zoo.get_entry("tiny", manifest).files[0].url == f"{server.url}/tiny/1/model.bin"
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == b"one"
    assert [r["path"] for r in server.log] == ["/tiny/1/model.bin"]
    shutil.copytree(tmp_path / "www", mirror)
    monkeypatch.setenv("FCBV_ZOO_URL", str(mirror))  # a folder
    assert zoo.get_entry("tiny", manifest).files[0].url == (mirror / "tiny" / "1" / "model.bin").as_uri()
    assert zoo.get_entry("tiny", manifest, base_url=server.url + "/x/").files[0].url == f"{server.url}/x/tiny/1/model.bin"
    monkeypatch.setenv("FCBV_ZOO_URL", "ftp://example.org/zoo")
    with pytest.raises(zoo.ZooError, match="FCBV_ZOO_URL 'ftp://example.org/zoo': expected an https://"):
        zoo.list_models(manifest)
    with pytest.raises(zoo.ZooError, match="base URL 'https:///zoo' names no host"):
        zoo.list_models(manifest, base_url="https:///zoo")


def test_offline_uses_only_the_cache_and_names_what_is_missing(server, tmp_path: Path, monkeypatch) -> None:
    manifest = versioned_zoo(tmp_path, {"1": b"one", "2": b"two"}, base_url=server.url)  # served from tmp_path/www
    cache = tmp_path / "cache"
    monkeypatch.setenv("FCBV_OFFLINE", "1")
    with pytest.raises(zoo.ZooError, match=r"tiny v2: offline \(FCBV_OFFLINE=1\) and not in the cache .*: model\.bin "
                                           r"\(from http://127.0.0.1:\d+/tiny/2/model.bin\); download it once online"):
        zoo.download("tiny", manifest, cache)
    assert server.log == []
    assert zoo.download("tiny", manifest, cache, offline=False)["model.bin"].read_bytes() == b"two"
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == b"two"  # offline, from the cache
    with pytest.raises(zoo.ZooError, match="tiny v1: offline"):
        zoo.download("tiny", manifest, cache, version="1")
    assert len(server.log) == 1
    monkeypatch.setenv("FCBV_ZOO_URL", str(tmp_path / "www"))  # a local mirror needs no network
    assert zoo.download("tiny", manifest, cache, version="1")["model.bin"].read_bytes() == b"one"
    monkeypatch.setenv("FCBV_OFFLINE", "maybe")
    with pytest.raises(zoo.ZooError, match="FCBV_OFFLINE='maybe': expected 1"):
        zoo.download("tiny", manifest, cache)


def test_the_cache_folder_follows_fcbv_home_then_xdg(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.delenv("FCBV_HOME", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert zoo.cache_dir() == tmp_path / "xdg" / "fcbv"
    monkeypatch.setenv("FCBV_HOME", str(tmp_path / "home"))
    assert zoo.cache_dir() == tmp_path / "home"
    monkeypatch.delenv("FCBV_HOME")
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/xdg")  # the XDG spec: ignore a relative path
    assert zoo.cache_dir() == Path.home() / ".cache" / "fcbv"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert zoo.cache_dir() == Path.home() / ".cache" / "fcbv"


def test_clear_removes_only_cache_files(server, tmp_path: Path) -> None:
    manifest = versioned_zoo(tmp_path, {"1": b"one", "2": b"two"}, base_url="../www")
    cache = tmp_path / "cache"
    (cache / "notes.txt").parent.mkdir()
    (cache / "notes.txt").write_text("mine")  # a cache folder shared with other files
    for version in ("1", "2"):
        zoo.download("tiny", manifest, cache, version=version)
    partial = cache / "downloads" / "tiny" / "2" / "x.part"
    partial.parent.mkdir(parents=True)
    partial.write_bytes(b"tw")
    shipped = cached_files(tmp_path / "www")
    removed, freed = zoo.clear("tiny", "2", cache)
    assert removed == [cache / "models" / "tiny" / "2", cache / "downloads" / "tiny" / "2"] and freed == 5
    assert cached_files(cache) == ["models/tiny/1/model.bin", "notes.txt"]
    assert zoo.clear("tiny", "2", cache) == ([], 0)
    assert zoo.clear(cache=cache) == ([cache / "models", cache / "downloads"], 3)  # downloads/ was left empty
    assert cached_files(cache) == ["notes.txt"] and cached_files(tmp_path / "www") == shipped
    with pytest.raises(zoo.ZooError, match="a version to clear needs the model's name"):
        zoo.clear(version="1", cache=cache)
    with pytest.raises(zoo.ZooError, match="model name '..' is not a plain"):
        zoo.clear("..", cache=cache)


def test_bad_names_and_manifests_are_clear_errors(tmp_path: Path) -> None:
    (tmp_path / "model.bin").write_bytes(b"w")
    manifest = write_manifest(tmp_path, "model.bin", b"w")
    with pytest.raises(zoo.ZooError, match="no model 'huge' in the zoo; available: tiny"):
        zoo.download("huge", manifest, tmp_path / "cache")
    with pytest.raises(zoo.ZooError, match="no model-zoo manifest"):
        zoo.list_models(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{\"models\": [{}]}")
    with pytest.raises(zoo.ZooError, match="not a valid model-zoo manifest"):
        zoo.list_models(tmp_path / "bad.json")


@pytest.mark.parametrize("field, value", [("file", "../../outside.bin"), ("file", "ABSOLUTE"), ("name", "../up"),
                                          ("version", ".."), ("version", "1/../../x")])
def test_manifest_names_that_leave_the_cache_are_refused(tmp_path: Path, field: str, value: str) -> None:
    payload = b"w" * 10
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, "model.bin", payload)
    data = json.loads(manifest.read_text())
    entry = data["models"][0]
    if field == "file":  # ABSOLUTE: a path in another folder of tmp_path
        entry["files"][0]["name"] = str(tmp_path / "elsewhere.bin") if value == "ABSOLUTE" else value
    else:
        entry[field] = value
    manifest.write_text(json.dumps(data))
    cache = tmp_path / "home" / "cache"
    with pytest.raises(zoo.ZooError, match=f"{field if field != 'file' else 'file name'} .*not a plain file or folder name"):
        zoo.download(entry["name"], manifest, cache)
    assert not cache.exists() and sorted(p.name for p in tmp_path.rglob("*.bin")) == ["model.bin"]


def test_the_shipped_manifest_lists_verifiable_entries() -> None:
    for entry in zoo.list_models():
        for f in entry.files:
            if f.url.startswith("file://"):
                local = Path(f.url[len("file://"):])
                assert local.stat().st_size == f.size and zoo.file_entry(local)["sha256"] == f.sha256


def test_zoo_commands(tmp_path: Path, monkeypatch, capsys) -> None:
    from fcbv.cli import main

    (tmp_path / "model.bin").write_bytes(b"weights")
    manifest = write_manifest(tmp_path, "model.bin", b"weights")
    monkeypatch.setenv("FCBV_HOME", str(tmp_path / "home"))
    assert main(["zoo", "list", "--manifest", str(manifest)]) == 0
    assert "tiny  v1  (default)" in capsys.readouterr().out
    assert main(["zoo", "download", "tiny", "--manifest", str(manifest)]) == 0
    assert (tmp_path / "home" / "models" / "tiny" / "1" / "model.bin").read_bytes() == b"weights"
    assert main(["zoo", "download", "nope", "--manifest", str(manifest)]) == 2
    assert "no model 'nope'" in capsys.readouterr().err


def test_zoo_commands_with_versions(tmp_path: Path, monkeypatch, capsys) -> None:
    from fcbv.cli import main

    manifest = versioned_zoo(tmp_path, {"1": b"one", "2": b"two"}, base_url="../www")
    home = tmp_path / "home"
    monkeypatch.setenv("FCBV_HOME", str(home))
    assert main(["zoo", "download", "tiny", "--model_version", "1", "--manifest", str(manifest)]) == 0
    assert str(home / "models" / "tiny" / "1" / "model.bin") in capsys.readouterr().out
    assert main(["zoo", "list", "--manifest", str(manifest)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"zoo {manifest}: files from {(tmp_path / 'www').as_uri()}/, cached in {home}")
    assert [line.split("  ")[:3] for line in lines[1:]] == [["tiny", "v2", "(default)"], ["tiny", "v1", "(cached)"]]
    assert main(["zoo", "download", "tiny", "--model_version", "3", "--manifest", str(manifest)]) == 2
    assert "tiny has no version '3'; versions: 2, 1" in capsys.readouterr().err
    assert main(["zoo", "download", "tiny", "--manifest", str(manifest), "--base_url", str(tmp_path / "nowhere")]) == 2
    assert "nowhere/tiny/2/model.bin" in capsys.readouterr().err
    assert main(["zoo", "clear", "tiny", "--model_version", "2"]) == 0
    assert capsys.readouterr().out.startswith("nothing cached for tiny v2 in ")
    assert main(["zoo", "clear"]) == 0
    assert capsys.readouterr().out == f"removed {home / 'models'}\n0.0 MB freed\n"
    assert not (home / "models").exists()
    assert main(["zoo", "clear", "--model_version", "2"]) == 2
    assert "a version to clear needs the model's name" in capsys.readouterr().err
