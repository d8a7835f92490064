"""The model zoo: file:// and local-HTTP downloads, sha256 checks, the cache, bad manifests."""

from __future__ import annotations

import http.server
import json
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


@pytest.fixture()
def served(tmp_path: Path):
    """A local HTTP server over tmp_path/www that counts requests; optionally truncates."""
    www = tmp_path / "www"
    www.mkdir()
    state = {"requests": 0, "truncate": False}

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(www), **k)

        def do_GET(self):
            state["requests"] += 1
            if state["truncate"]:  # promise more bytes than are sent, then hang up
                data = (www / self.path.lstrip("/")).read_bytes()
                self.send_response(200)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data[: len(data) // 2])
                self.wfile.flush()
                self.connection.close()
                return
            super().do_GET()

        def log_message(self, *a):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield www, f"http://127.0.0.1:{server.server_address[1]}", state
    server.shutdown()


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


def test_download_over_http_and_reuse_from_the_cache(served, tmp_path: Path) -> None:
    www, base, state = served
    payload = b"onnx" * 1000
    (www / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{base}/model.bin", payload)
    cache = tmp_path / "cache"
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert zoo.download("tiny", manifest, cache)["model.bin"].read_bytes() == payload
    assert state["requests"] == 1


def test_a_tampered_file_is_rejected_and_never_reaches_the_cache(served, tmp_path: Path) -> None:
    www, base, _ = served
    good = b"good weights"
    (tmp_path / "model.bin").write_bytes(good)
    manifest = write_manifest(tmp_path, f"{base}/model.bin", good)
    (www / "model.bin").write_bytes(b"evil weights")
    cache = tmp_path / "cache"
    with pytest.raises(zoo.ZooError, match="rejected, the download does not match") as error:
        zoo.download("tiny", manifest, cache)
    assert zoo.file_entry(tmp_path / "model.bin")["sha256"] in str(error.value)  # both hashes named
    folder = cache / "models" / "tiny" / "1"
    assert not folder.exists() or not any(folder.iterdir())


def test_an_interrupted_download_leaves_no_partial_file(served, tmp_path: Path) -> None:
    www, base, state = served
    payload = b"x" * 200_000
    (www / "model.bin").write_bytes(payload)
    (tmp_path / "model.bin").write_bytes(payload)
    manifest = write_manifest(tmp_path, f"{base}/model.bin", payload)
    state["truncate"] = True
    cache = tmp_path / "cache"
    with pytest.raises(zoo.ZooError, match="tiny/model.bin"):
        zoo.download("tiny", manifest, cache)
    folder = cache / "models" / "tiny" / "1"
    assert not folder.exists() or not any(folder.iterdir())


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
    assert "tiny  v1" in capsys.readouterr().out
    assert main(["zoo", "download", "tiny", "--manifest", str(manifest)]) == 0
    assert (tmp_path / "home" / "models" / "tiny" / "1" / "model.bin").read_bytes() == b"weights"
    assert main(["zoo", "download", "nope", "--manifest", str(manifest)]) == 2
    assert "no model 'nope'" in capsys.readouterr().err
