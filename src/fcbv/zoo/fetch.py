"""Downloads for the zoo that survive a dropped connection: HTTP(S) with resume, and ``file://``.

:class:`ResumableDownload` is a pooch downloader. It streams a file into a *partial* file of
the cache's ``downloads/`` folder, named after the file and its expected sha256; when a
transfer stops early it asks again with an HTTP ``Range`` header for the rest (a server that
ignores it sends the whole file, which then starts over), up to :data:`ATTEMPTS` times per
download, and a later download resumes from the partial file too. Only a complete file is
handed to pooch, which checks its sha256 before it enters the cache, so a model folder never
holds a half-written or unverified file. A server that sends more bytes than the manifest says
is cut off. It uses ``urllib`` (and rich for the progress bar); nothing here imports torch.
"""

from __future__ import annotations

import http.client
import shutil
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import BinaryIO
from urllib.parse import unquote, urlparse

#: Transfers per download before it gives up (each resumes where the previous one stopped).
ATTEMPTS = 3
#: Seconds a connection may stay silent before the transfer counts as interrupted.
TIMEOUT_S = 60.0
#: Seconds to wait before attempt ``i + 1`` (``RETRY_WAIT_S * i``).
RETRY_WAIT_S = 0.5
#: Bytes read per chunk.
CHUNK = 1 << 16
#: HTTP codes worth another attempt (a timeout, throttling, a server's passing trouble).
RETRIED_HTTP_CODES = (408, 429, 500, 502, 503, 504)


class DownloadError(Exception):
    """A transfer that failed for good (``retry`` False) or was cut short (``retry`` True)."""

    def __init__(self, message: str, retry: bool = False) -> None:
        super().__init__(message)
        self.retry = retry


def copy_file_url(url: str, output_file, pooch=None) -> None:
    """pooch downloader for ``file://`` URLs (a local folder or mirror)."""
    source = Path(unquote(urlparse(url).path))
    if not source.is_file():
        raise DownloadError(f"no such file {source}")
    with open(source, "rb") as src:
        if isinstance(output_file, (str, Path)):
            with open(output_file, "wb") as dst:
                shutil.copyfileobj(src, dst)
        else:
            shutil.copyfileobj(src, output_file)


class ResumableDownload:
    """pooch downloader for ``http(s)://`` URLs that resumes an interrupted transfer.

    Args:
        partial: Where the bytes received so far are kept between attempts (and downloads).
        size: The file's size in bytes, from the manifest.
        label: What to call the file in messages and the progress bar.
        progress: Show a progress bar (rich) on stderr.
        attempts: Transfers before giving up (:data:`ATTEMPTS`).
    """

    def __init__(self, partial: Path, size: int, label: str, progress: bool = False, attempts: int = ATTEMPTS) -> None:
        self.partial, self.size, self.label, self.progress, self.attempts = Path(partial), int(size), label, progress, attempts
        self.requests: list[dict[str, str]] = []  # the headers of each request sent (for the record, and tests)

    def __call__(self, url: str, output_file, pooch=None) -> None:
        """Fetch ``url`` completely into ``partial``, then move it to ``output_file``."""
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        for attempt in range(self.attempts):
            try:
                self._transfer(url)
                break
            except DownloadError as error:
                if not error.retry:
                    raise
                last = error
            if attempt + 1 < self.attempts:
                time.sleep(RETRY_WAIT_S * (attempt + 1))
        else:
            kept = self.received()
            raise DownloadError(f"interrupted {self.attempts} times ({last}); {kept} of {self.size} bytes are kept "
                                f"in {self.partial}, and the next download resumes from there")
        if isinstance(output_file, (str, Path)):
            shutil.move(str(self.partial), str(output_file))
        else:
            with open(self.partial, "rb") as src:
                shutil.copyfileobj(src, output_file)
            self.partial.unlink()

    def received(self) -> int:
        """Bytes of the file received so far (the partial file's size)."""
        return self.partial.stat().st_size if self.partial.exists() else 0

    def _transfer(self, url: str) -> None:
        offset = self.received()
        if offset > self.size:  # not this file's beginning: start over
            self.partial.unlink()
            offset = 0
        if offset == self.size and offset > 0:
            return  # complete already; pooch checks its hash
        headers = {"User-Agent": "fcbv-zoo", "Accept-Encoding": "identity"}
        if offset:
            headers["Range"] = f"bytes={offset}-"
        self.requests.append(headers)
        try:
            response = urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=TIMEOUT_S)
        except urllib.error.HTTPError as error:
            if error.code == 416 and offset:  # the range does not fit this file: start over
                self.partial.unlink()
                raise DownloadError(f"HTTP 416 for bytes {offset}-", retry=True) from None
            raise DownloadError(f"HTTP {error.code} {error.reason}", retry=error.code in RETRIED_HTTP_CODES) from None
        except (urllib.error.URLError, OSError, http.client.HTTPException) as error:
            raise DownloadError(str(getattr(error, "reason", error)), retry=True) from None
        with response:
            if offset and response.status == 206:
                start = (response.headers.get("Content-Range") or "").removeprefix("bytes ").split("-")[0]
                if start != str(offset):
                    self.partial.unlink()
                    raise DownloadError(f"the server resumed at byte {start or '?'}, not {offset}", retry=True)
            elif response.status == 200:
                offset = 0  # the whole file (a server without Range support)
            else:
                raise DownloadError(f"unexpected HTTP {response.status}")
            with open(self.partial, "ab" if offset else "wb") as out:
                self._copy(response, out, offset)

    def _copy(self, response, out: BinaryIO, offset: int) -> None:
        bar = _Bar(self.label, self.size, offset) if self.progress else None
        try:
            while True:
                try:
                    chunk = response.read(CHUNK)
                except (OSError, http.client.HTTPException) as error:
                    raise DownloadError(f"connection lost after {offset} of {self.size} bytes ({error})", retry=True) from None
                if not chunk:
                    break
                offset += len(chunk)
                if offset > self.size:
                    out.close()
                    self.partial.unlink()
                    raise DownloadError(f"rejected, the server sent more than the manifest's {self.size} bytes")
                out.write(chunk)
                if bar is not None:
                    bar.advance(len(chunk))
        finally:
            if bar is not None:
                bar.stop()
        if offset < self.size:
            raise DownloadError(f"connection closed after {offset} of {self.size} bytes", retry=True)


class _Bar:
    """A one-task rich progress bar on stderr."""

    def __init__(self, label: str, total: int, done: int) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, DownloadColumn, Progress, TransferSpeedColumn

        self.progress = Progress("{task.description}", BarColumn(), DownloadColumn(), TransferSpeedColumn(),
                                 console=Console(stderr=True), transient=False)
        self.task = self.progress.add_task(label, total=total, completed=done)
        self.progress.start()

    def advance(self, n: int) -> None:
        self.progress.advance(self.task, n)

    def stop(self) -> None:
        self.progress.stop()

