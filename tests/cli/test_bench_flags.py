"""`mmp bench` flags that must be refused in one line before anything is
written (the bad-input rule): the command's main() as its process runs it
(tests/support/in_process.py), a real process for the Dask runs, and
for the scheduler real sockets on 127.0.0.1 that are no Dask scheduler."""

from __future__ import annotations

import json
import os
import socket
import threading

import pytest

from mmp_astar.bench.cluster import check_scheduler_address
from mmp_astar.errors import InputError

from model_server import refused_port
from repo_paths import DEMO
from run_helpers import mmp as run_mmp

FORM = "tcp://HOST:PORT or tls://HOST:PORT (HOST a name, an IPv4 address or [IPv6]; PORT 1..65535)"


def mmp(*args, env=None, timeout=90):
    """Without the developer's MMP_CONFIG and MMP_DASK_SCHEDULER, ``env``
    added (run_helpers.mmp: in this process unless the run is a Dask one)."""
    # The timeout is a hang guard only: each case must end long before it.
    full_env = {k: v for k, v in os.environ.items() if k not in ("MMP_CONFIG", "MMP_DASK_SCHEDULER")}
    return run_mmp(*args, timeout=timeout, env={**full_env, **(env or {})})


@pytest.fixture
def dataset(tmp_path):
    root = tmp_path / "ds" / "g"
    root.mkdir(parents=True)
    (root / "q.json").write_text(DEMO.read_text())
    return root.parent


def bench(dataset, out, *flags, env=None):
    return mmp("bench", "--dataset", dataset, "--methods", "astar", "--out", out, *flags, env=env)


def assert_refused(proc, message, status=2):
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    assert proc.stderr == f"mmp: error: {message}\n", proc.stderr


# ------------------------------------------------------------------ item 10: bounded counts


@pytest.mark.parametrize(
    "flags, message",
    [
        (
            ("--max-concurrency", "99999999999999999999"),
            "--max-concurrency 99999999999999999999 must be within 1..1024",
        ),
        (("--max-concurrency", "1025"), "--max-concurrency 1025 must be within 1..1024"),
        (("--max-concurrency", "0"), "--max-concurrency 0 must be within 1..1024"),
        (("--workers", "257"), "--workers 257 must be within 1..256 (each Dask worker is a process of about 65 MB)"),
        (("--workers", "0"), "--workers 0 must be within 1..256 (each Dask worker is a process of about 65 MB)"),
    ],
)
def test_counts_out_of_bounds_are_one_line_and_write_nothing(dataset, tmp_path, flags, message):
    out = tmp_path / "out"
    assert_refused(bench(dataset, out, *flags), message)
    assert not out.exists()


def test_counts_on_their_bounds_run(dataset, tmp_path):
    proc = bench(dataset, tmp_path / "out", "--max-concurrency", "1024", "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "results.jsonl").exists()


# ------------------------------------------------------------------ item 11: the address's form


ACCEPTED_ADDRESSES = [
    "tcp://127.0.0.1:8786",
    "tls://10.0.0.1:1",
    "tcp://[::1]:65535",
    "tcp://[fe80::1]:8786",
    "tcp://localhost:8786",
    "tcp://scheduler.example.org.:8786",
    "tcp://node-1:8786",
]
REFUSED_ADDRESSES = [
    "foo",
    "http://127.0.0.1:8786",
    "tcp://[::1",
    "tcp://[::1]",
    "tcp://[::1]8786",
    "tcp://[nothost]:8786",
    "inproc://x",
    "tcp://127.0.0.1",
    "tcp://127.0.0.1:0",
    "tcp://127.0.0.1:65536",
    "tcp://127.0.0.1:+80",
    "tcp://127.0.0.1:８０",
    "tcp://:8786",
    "tcp://::1:8786",
    "tcp://256.1.1.1:8786",
    "tcp://1.2.3:8786",
    "tcp://-bad-.org:8786",
    "tcp://a..b:8786",
    "tcp://host name:8786",
    "tcp://h:8786/path",
    "tcp://" + "a" * 64 + ":1",
    "TCP://127.0.0.1:8786",
    "tcp//127.0.0.1:8786",
    "",
]


@pytest.mark.parametrize("address", ACCEPTED_ADDRESSES)
def test_scheduler_addresses_of_the_documented_form_pass(address):
    assert check_scheduler_address(address) == address


@pytest.mark.parametrize("address", REFUSED_ADDRESSES)
def test_other_scheduler_addresses_are_refused(address):
    with pytest.raises(InputError) as err:
        check_scheduler_address(address)
    assert str(err.value) == f"--scheduler {address!r} is not {FORM}"


@pytest.mark.parametrize("address", ["foo", "http://127.0.0.1:8786", "tcp://[::1", "inproc://x"])
def test_a_malformed_scheduler_is_one_line_at_once_and_leaves_no_folder(dataset, tmp_path, address):
    # These waited 41 s for distributed, printed a traceback and left an empty OUT.
    out = tmp_path / "out"
    proc = bench(dataset, out, "--executor", "dask", "--scheduler", address)
    assert_refused(proc, f"--scheduler {address!r} is not {FORM}")
    assert not out.exists()


def test_a_malformed_scheduler_from_the_environment_names_the_variable(dataset, tmp_path):
    out = tmp_path / "out"
    proc = bench(dataset, out, "--executor", "dask", env={"MMP_DASK_SCHEDULER": "localhost:8786"})
    assert_refused(proc, f"$MMP_DASK_SCHEDULER 'localhost:8786' is not {FORM}")
    assert not out.exists()


def test_a_bad_connect_timeout_is_bad_input(dataset, tmp_path):
    proc = bench(
        dataset,
        tmp_path / "out",
        "--executor",
        "dask",
        "--scheduler",
        "tcp://127.0.0.1:9",
        env={"MMP_DASK_CONNECT_TIMEOUT": "inf"},
    )
    assert_refused(proc, "$MMP_DASK_CONNECT_TIMEOUT 'inf' must be seconds, > 0 and at most 3600")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ item 4: a peer that is no scheduler


class Peer:
    """A TCP server on 127.0.0.1 that accepts every connection, sends
    ``greeting`` (maybe nothing) and then holds it open without a word."""

    def __init__(self, greeting: bytes = b""):
        self.greeting = greeting
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = "tcp://127.0.0.1:%d" % self.sock.getsockname()[1]
        self.accepted = 0
        self.conns = []
        self.thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.accepted += 1
            self.conns.append(conn)
            if self.greeting:
                conn.sendall(self.greeting)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.sock.close()
        for c in self.conns:
            c.close()


@pytest.mark.cluster
@pytest.mark.parametrize(
    "greeting, reason",
    [
        (b"", "no answer within 2 s"),  # hung past 300 s
        (b"SSH-2.0-OpenSSH_9.2\r\n", "it did not answer as a Dask scheduler"),  # MemoryError: 2.82 EiB, a traceback
    ],
)
def test_a_peer_that_is_no_scheduler_is_one_line_and_the_run_ends(dataset, tmp_path, greeting, reason):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    with Peer(greeting) as peer:
        proc = bench(
            dataset, out, "--executor", "dask", "--scheduler", peer.address, env={"MMP_DASK_CONNECT_TIMEOUT": "2"}
        )
    assert peer.accepted >= 1  # it did get as far as the peer
    assert_refused(proc, f"cannot reach the Dask scheduler {peer.address}: {reason}", status=1)
    assert not out.exists()


@pytest.mark.cluster
def test_a_closed_port_says_connection_refused(dataset, tmp_path):
    pytest.importorskip("distributed")
    with refused_port() as port:
        address = "tcp://127.0.0.1:%d" % port
        flags = ["--executor", "dask", "--scheduler", address]
        proc = bench(dataset, tmp_path / "out", *flags, env={"MMP_DASK_CONNECT_TIMEOUT": "3"})
    assert_refused(
        proc, f"cannot reach the Dask scheduler {address}: no answer within 3 s (connection refused)", status=1
    )


# ------------------------------------------------------------------ item 8: a query id clash, from the command


def test_two_files_with_one_query_id_are_refused_before_anything_is_written(tmp_path):
    demo = json.loads(DEMO.read_text())
    root = tmp_path / "ds" / "g"
    root.mkdir(parents=True)
    pair = dict(demo)
    pair.pop("start", None), pair.pop("goal", None)
    pair["start_goal"] = [[demo["start"], demo["goal"]], [demo["goal"], demo["start"]]]
    (root / "a.json").write_text(json.dumps(pair))
    (root / "a#0.json").write_text(DEMO.read_text())
    out = tmp_path / "out"
    proc = bench(tmp_path / "ds", out)
    assert_refused(
        proc, f"{tmp_path / 'ds'}: g/a#0.json and g/a.json both give query id 'g/a#0'; rename one of the files"
    )
    assert not out.exists()


# ------------------------------------------------------------------ items 6, 9, 19: method names, from the command


@pytest.mark.parametrize(
    "methods, message",
    [
        ("wastar:inf", "method 'wastar:inf': the weight inf is not a finite number"),
        (
            "wastarXYZ:2",
            "unknown method 'wastarXYZ:2' (astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, "
            "corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only)",
        ),
        (
            "mmp-astar/normalised/progress",
            "method 'mmp-astar/normalised/progress': two decay schedules ('normalised', 'progress'); name one",
        ),
    ],
)
def test_refused_methods_write_nothing(dataset, tmp_path, methods, message):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", dataset, "--methods", methods, "--out", out)
    assert_refused(proc, message)
    assert not out.exists()


def test_close_weights_are_two_rows_of_two_names(dataset, tmp_path):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", dataset, "--methods", "wastar:1.0000001:1.0000002", "--out", out)
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines() if line.strip()]
    names = [r["method"] for r in rows if r.get("method", "").startswith("wastar")]
    assert names == ["wastar:1.0000001", "wastar:1.0000002"]
    summary = json.loads((out / "summary.json").read_text())
    assert {"wastar:1.0000001", "wastar:1.0000002"} <= set(summary)


@pytest.mark.cluster
def test_tls_without_tls_settings_says_so_instead_of_blaming_the_peer(dataset, tmp_path):
    pytest.importorskip("distributed")
    with Peer() as peer:
        address = peer.address.replace("tcp://", "tls://")
        proc = bench(
            dataset,
            tmp_path / "out",
            "--executor",
            "dask",
            "--scheduler",
            address,
            env={"MMP_DASK_CONNECT_TIMEOUT": "2"},
        )
    assert_refused(
        proc,
        f"--scheduler {address}: tls:// needs Dask's client TLS settings "
        "(distributed.comm.tls.ca-file and .client.cert), and none are configured",
    )
    assert not (tmp_path / "out").exists()
