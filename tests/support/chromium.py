"""Debian's headless Chromium on a local page, for the tests that check
report.html in a real browser (tests/bench/test_report_html.py and
test_report_drops.py): what the page printed, its console lines, and the
requests it made, seen by a loopback proxy that answers nothing.

Without chromium a test that browses is skipped with a message, except under
CI=true, where a missing browser fails it (scripts/bootstrap.sh installs it)."""

import os
import shutil
import socket
import subprocess
import threading
from pathlib import Path

import pytest

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")
# Hosts Chromium itself calls at start-up whatever the page (component updates,
# sign-in, network time); a request to any other host came from the page.
BROWSER_OWN = ("google.com", "googleapis.com", "gvt1.com", "gstatic.com")


def chromium():
    path = shutil.which("chromium")
    if path is None:
        if IN_CI:
            pytest.fail("Debian's chromium is not installed (CI=true: a skip is a failure; scripts/bootstrap.sh)")
        pytest.skip("Debian's chromium is not installed (scripts/bootstrap.sh installs it)")
    return path


class Recorder:
    """A loopback proxy that answers nothing and records the first line of every request."""

    def __init__(self):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.requests, self._stop = [], threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self._stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            conn.settimeout(2)
            try:
                first = conn.recv(4096).split(b"\r\n", 1)[0].decode("latin-1")
            except OSError:
                first = "(no request line)"
            self.requests.append(first)
            conn.close()

    def close(self):
        self._stop.set()
        self.thread.join(5)
        self.sock.close()

    def from_page(self):
        """Requests to hosts other than the browser's own services."""
        out = []
        for line in self.requests:
            parts = line.split()
            target = parts[1] if len(parts) > 1 else line
            host = target.split("://", 1)[-1].split("/", 1)[0].rsplit(":", 1)[0]
            if not any(host == h or host.endswith("." + h) for h in BROWSER_OWN):
                out.append(line)
        return out


def browse(page: Path, profile: Path, mode: str, *extra):
    """(stdout, console lines, requests from the page) of headless Chromium on
    ``page``; ``mode``: --dump-dom or --screenshot=PATH (without one it never ends)."""
    # The browser is not under test: the sanitizer runtime test.sh preloads into
    # Python (and so into its children) keeps Chromium from ever finishing.
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "ASAN_OPTIONS", "UBSAN_OPTIONS")}
    proxy = Recorder()
    try:
        proc = subprocess.run(
            [
                chromium(),
                "--headless",
                "--disable-gpu",
                "--no-sandbox",
                f"--user-data-dir={profile}",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-extensions",
                "--disable-sync",
                f"--proxy-server=http://127.0.0.1:{proxy.port}",
                "--enable-logging=stderr",
                "--v=0",
                mode,
                *extra,
                page.resolve().as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=180,
            env=env,
        )
    finally:
        proxy.close()
    assert proc.returncode == 0, proc.stderr[-2000:]
    console = [line for line in proc.stderr.splitlines() if ":CONSOLE" in line]
    return proc.stdout, console, proxy.from_page()
