"""Cost before and after a study (docs/design.md section 10.5): `mmp bench
--dry-run` says what a run would send, sending nothing, writing nothing and
needing no key; its counts are what the real run then sends to a loopback
server; prices from the config file and flags give the cost in report.md and
summary.json. Real `mmp` processes against a counting loopback server."""

import json
import math
import os
import re
import threading

import pytest

from model_server import FakeModelServer, chat_reply, has_images
from run_helpers import mmp, rows_of

KEY_VAR = "MMP_DRY_RUN_TEST_KEY"


@pytest.fixture(scope="module")
def dataset(complexity_set):
    """10 queries (2 per complexity level) and one whose start is blocked (a skipped query)."""
    root = complexity_set(per_level=2, seed=7)
    bad = json.loads((root / "level_1" / "query_1.json").read_text())
    bad["start"] = [0, 0]  # the border: blocked
    (root / "level_1" / "query_9.json").write_text(json.dumps(bad))
    return root


class Counting:
    """Answers LLM requests with one waypoint and VLM requests with candidate 1;
    keeps every request's kind and text (as the server decoded it) and the
    completion tokens it reported."""

    def __init__(self):
        self.lock = threading.Lock()
        self.seen = []  # (kind, text, image count)
        self.completion = {"llm": [], "vlm": []}

    def __call__(self, req):
        texts, images = [], 0
        for message in req.json["messages"]:
            content = message["content"]
            if isinstance(content, str):
                texts.append(content)
            else:
                texts += [p["text"] for p in content if p["type"] == "text"]
                images += sum(1 for p in content if p["type"] == "image_url")
        kind = "vlm" if has_images(req) else "llm"
        with self.lock:
            n = len(self.seen)
            self.seen.append((kind, "".join(texts), images))
            out = 5 + n % 4
            self.completion[kind].append(out)
        if kind == "vlm":
            return chat_reply(json.dumps({"selected_waypoints": [1]}), prompt_tokens=900, completion_tokens=out)
        return chat_reply("Generated Path: [[50, 30]]", prompt_tokens=300 + n, completion_tokens=out)

    def of(self, kind):
        return [s for s in self.seen if s[0] == kind]


def model(server, *, vlm=True):
    flags = ["--llm", "custom:fake", "--llm-base-url", server.base_url, "--api-key-env", KEY_VAR]
    if vlm:
        return flags + ["--vlm", "custom:fake-vl", "--vlm-base-url", server.base_url]
    return flags + ["--vlm", "clearance"]


def no_key():
    env = dict(os.environ)
    env.pop(KEY_VAR, None)
    return env


def with_key():
    return {**os.environ, KEY_VAR: "sk-dry-run-test-0123456789"}


def tree(path):
    """Every path under ``path`` with its size and mtime: what a command changed."""
    out = {}
    for root, dirs, files in os.walk(path):
        for name in dirs + files:
            p = os.path.join(root, name)
            st = os.lstat(p)
            out[p] = (st.st_size, st.st_mtime_ns)
    return out


def stage_line(stdout, stage):
    """(calls, cached, to_send, uncertain, prompt characters, prompt tokens) from the dry run's lines."""
    m = re.search(
        rf"^{stage} \S+ at \S+: (\d+) calls, (\d+) of \d+ answered by the cache, (\d+) to send"
        rf"(?: \((\d+) of them after an LLM reply not known yet)?",
        stdout,
        re.M,
    )
    assert m, stdout
    after = stdout[m.end() :]
    p = re.search(r"^  prompt: (\d+) characters, about (\d+) tokens", after, re.M)
    assert p, stdout
    return (int(m[1]), int(m[2]), int(m[3]), int(m[4] or 0), int(p[1]), int(p[2]))


def tokens(text):
    """The template count, written out here from its definition (1.91 a group of up to
    three digits, 0.65 a symbol, 1.05 a word), per call rounded up."""
    digits = symbols = words = 0
    i = 0
    while i < len(text):
        c = text[i]
        if c.isdigit() and c.isascii():
            j = i
            while j < len(text) and text[j].isdigit() and text[j].isascii():
                j += 1
            digits += math.ceil((j - i) / 3)
            i = j
            continue
        if c.isascii() and c.isalpha():
            j = i
            while j < len(text) and text[j].isascii() and text[j].isalpha():
                j += 1
            words += 1
            i = j
            continue
        if not (c.isspace() or c.isalnum() or c == "_"):
            symbols += 1
        i += 1
    return math.ceil(1.91 * digits + 0.65 * symbols + 1.05 * words)


def test_a_dry_run_sends_nothing_writes_nothing_needs_no_key_and_counts_what_the_run_sends(tmp_path, dataset):
    counting = Counting()
    out = tmp_path / "out"
    with FakeModelServer(responder=counting) as server:
        flags = ["bench", "--dataset", dataset, *model(server, vlm=False), "--out", out]
        before = tree(tmp_path)
        dry = mmp(*flags, "--dry-run", env=no_key())
        assert dry.returncode == 0, dry.stderr
        assert server.requests == []  # nothing reached the server
        assert tree(tmp_path) == before and not out.exists()  # no folder made, no cache opened for writing
        assert "sk-dry" not in dry.stdout + dry.stderr
        # Without the key the run itself is refused: the dry run did not need it.
        refused = mmp(*flags, env=no_key())
        assert refused.returncode == 1 and f"set the environment variable {KEY_VAR}" in refused.stderr
        assert not out.exists()
        real = mmp(*flags, env=with_key())
    assert real.returncode == 0, real.stderr
    assert "10 to run, 1 skipped (no call), start blocked 1" in dry.stdout
    sent = counting.of("llm")
    assert len(sent) == 10 and counting.of("vlm") == []  # one LLM call a planned query; the VLM is offline
    calls, cached, to_send, uncertain, chars, toks = stage_line(dry.stdout, "llm")
    assert (calls, cached, to_send, uncertain) == (10, 0, 10, 0)
    assert chars == sum(len(text) for _, text, _ in sent)
    assert toks == sum(tokens(text) for _, text, _ in sent)
    assert "completion: at most 10240 tokens (max_tokens 1024 a call)" in dry.stdout
    assert "vlm clearance: offline, no call, no cost" in dry.stdout


def test_the_vlm_calls_after_cached_llm_replies_are_counted_exactly(tmp_path, dataset):
    """A first run asks the LLM only; a dry run of mmp-astar on its cache finds every
    LLM reply there, so the VLM requests it renders are the ones the next run sends."""
    counting = Counting()
    first, second = tmp_path / "first", tmp_path / "second"
    with FakeModelServer(responder=counting) as server:
        llm_only = ["bench", "--dataset", dataset, "--methods", "astar,llm-astar", *model(server, vlm=False)]
        assert mmp(*llm_only, "--out", first, env=with_key()).returncode == 0
        cache = first / "responses.sqlite"
        full = ["bench", "--dataset", dataset, *model(server), "--cache", cache]
        # Before the cache: every VLM call waits on an LLM reply not known yet.
        blind = mmp("bench", "--dataset", dataset, *model(server), "--dry-run", env=no_key())
        assert blind.returncode == 0, blind.stderr
        n_first = len(counting.seen)
        before = tree(first)
        dry = mmp(*full, "--dry-run", env=no_key())
        assert dry.returncode == 0, dry.stderr
        assert len(counting.seen) == n_first and tree(first) == before  # the cache read, not written
        real = mmp(*full, "--out", second, env=with_key())
    assert real.returncode == 0, real.stderr
    assert len(counting.of("llm")) == 10  # the first run's; the second found them all in the cache
    vlm_sent = counting.of("vlm")
    assert stage_line(blind.stdout, "llm")[:3] == (10, 0, 10)
    assert stage_line(blind.stdout, "vlm")[:4] == (10, 0, 10, 10)
    assert len(vlm_sent) <= 10
    assert stage_line(dry.stdout, "llm")[:4] == (10, 10, 0, 0)  # 10 of 10 answered by the cache
    calls, cached, to_send, uncertain, chars, toks = stage_line(dry.stdout, "vlm")
    assert (calls, cached, to_send, uncertain) == (len(vlm_sent), 0, len(vlm_sent), 0)
    assert chars == sum(len(text) for _, text, _ in vlm_sent)
    assert toks == sum(tokens(text) for _, text, _ in vlm_sent)
    assert f"{2 * len(vlm_sent)} images (768 x " in dry.stdout
    # After the second run the cache answers everything: nothing left to send.
    again = mmp(*full, "--dry-run", env=no_key())
    assert stage_line(again.stdout, "vlm")[:3] == (len(vlm_sent), len(vlm_sent), 0)
    assert "total: 0 calls to send" in again.stdout


def test_a_resumed_dry_run_counts_the_queries_left_and_the_typical_completion(tmp_path, dataset):
    counting = Counting()
    out = tmp_path / "out"
    with FakeModelServer(responder=counting) as server:
        flags = ["bench", "--dataset", dataset, *model(server, vlm=False), "--out", out]
        assert mmp(*flags, env=with_key()).returncode == 0
        # As if the run had been stopped after its first 4 planned queries, and its cache lost.
        rows = rows_of(out)
        planned = list(dict.fromkeys(r["qid"] for r in rows if not r.get("error")))[:4]
        kept = [r for r in rows if r.get("error") or r["qid"] in planned]
        (out / "results.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in kept))
        (out / "responses.sqlite").unlink()
        before = tree(out)
        dry = mmp(*flags, "--resume", "--dry-run", env=no_key())
        n = len(counting.seen)
    assert dry.returncode == 0, dry.stderr
    assert n == 10 and tree(out) == before
    assert "6 to run, 5 done in the earlier session" in dry.stdout  # 4 planned + the skipped one (final)
    assert stage_line(dry.stdout, "llm")[:3] == (6, 0, 6)
    typical = sum(counting.completion["llm"]) / len(counting.completion["llm"])
    assert f"typically {6 * typical:.0f} ({typical:.0f} a call, mean of 10 calls in " in dry.stdout


def test_prices_from_the_config_file_and_flags_give_the_cost_per_stage_and_query(tmp_path, dataset):
    counting = Counting()
    out = tmp_path / "out"
    config = tmp_path / "config.toml"
    config.write_text("[providers.custom]\nprice_in = 2.5\nprice_out = 10\n")
    with FakeModelServer(responder=counting) as server:
        proc = mmp(
            "--config",
            config,
            "bench",
            "--dataset",
            dataset,
            *model(server),
            "--vlm-price",
            "0.5,1.5",
            "--out",
            out,
            env=with_key(),
        )
    assert proc.returncode == 0, proc.stderr
    by_qid = {r["qid"]: r for r in rows_of(out) if r["method"] == "mmp-astar"}  # it sees both stages
    llm_in = sum(r["llm_tokens_in"] for r in by_qid.values())
    llm_out = sum(r["llm_tokens_out"] for r in by_qid.values())
    vlm_in = sum(r["vlm_tokens_in"] for r in by_qid.values())
    vlm_out = sum(r["vlm_tokens_out"] for r in by_qid.values())
    assert llm_in == sum(300 + i for i, s in enumerate(counting.seen) if s[0] == "llm")  # what the server said
    llm_cost = (llm_in * 2.5 + llm_out * 10) / 1e6
    vlm_cost = (vlm_in * 0.5 + vlm_out * 1.5) / 1e6
    calls = json.loads((out / "summary.json").read_text())["model_calls"]
    llm, vlm = calls["stages"]["llm"], calls["stages"]["vlm"]
    assert (llm["price_in"], llm["price_out"], vlm["price_in"], vlm["price_out"]) == (2.5, 10, 0.5, 1.5)
    assert llm["cost_usd"] == pytest.approx(llm_cost) and vlm["cost_usd"] == pytest.approx(vlm_cost)
    assert llm["cost_per_query_usd"] == pytest.approx(llm_cost / 10)
    assert calls["cost_usd"] == pytest.approx(llm_cost + vlm_cost)
    md = (out / "report.md").read_text()
    n_vlm = vlm["queries"]
    assert (
        f"| llm | 10 | {llm_in} | {llm_out} | {llm_in / 10:.1f} | {llm_out / 10:.1f} | 2.5 | 10 | "
        f"{llm_cost:.6f} | {llm_cost / 10:.6f} |"
    ) in md
    assert f"| vlm | {n_vlm} | {vlm_in} | {vlm_out} | " in md and f"| 0.5 | 1.5 | {vlm_cost:.6f} |" in md
    assert f"Total cost: {llm_cost + vlm_cost:.6f} USD." in md
    # mmp report prices the rows again with the run's prices (run.json).
    (out / "report.md").unlink()
    assert mmp("report", out).returncode == 0
    assert f"Total cost: {llm_cost + vlm_cost:.6f} USD." in (out / "report.md").read_text()


def test_without_a_price_the_cost_says_so(tmp_path, dataset):
    counting = Counting()
    out = tmp_path / "out"
    with FakeModelServer(responder=counting) as server:
        proc = mmp("bench", "--dataset", dataset, *model(server, vlm=False), "--limit", 3, "--out", out, env=with_key())
        dry = mmp("bench", "--dataset", dataset, *model(server, vlm=False), "--limit", 3, "--dry-run", env=no_key())
    assert proc.returncode == 0, proc.stderr
    calls = json.loads((out / "summary.json").read_text())["model_calls"]
    assert calls["stages"]["llm"]["cost_usd"] is None and calls["cost_usd"] is None
    assert "| no price set | no price set |" in (out / "report.md").read_text()
    assert "cost: no price set (--llm-price IN,OUT or price_in/price_out in the config file)" in dry.stdout


def test_a_dry_run_with_a_price_gives_the_upper_bound_by_hand(tmp_path, dataset):
    counting = Counting()
    with FakeModelServer(responder=counting) as server:
        dry = mmp("bench", "--dataset", dataset, *model(server, vlm=False), "--llm-price", "3,12", "--dry-run")
    assert dry.returncode == 0, dry.stderr
    toks = stage_line(dry.stdout, "llm")[5]
    bound = (toks * 3 + 10 * 1024 * 12) / 1e6
    assert f"cost: at most {bound:.4f} USD (price 3 in, 12 out per million tokens)" in dry.stdout
    assert f"total: 10 calls to send (no cache file yet); cost at most {bound:.4f} USD" in dry.stdout


@pytest.mark.parametrize(
    "flag, value, says",
    [
        ("--llm-price", "-1,2", "price in -1.0: a price is a number within 0..100000"),
        ("--llm-price", "nan,2", "price in nan: a price is a number within 0..100000"),
        ("--vlm-price", "1,inf", "price out inf: a price is a number within 0..100000"),
        ("--llm-price", "1e308,1e308", "price in 1e+308: a price is a number within 0..100000"),
        ("--vlm-price", "1,100001", "price out 100001.0: a price is a number within 0..100000"),
        ("--llm-price", "cheap", "'cheap': give IN,OUT"),
        ("--llm-price", "1", "'1': give IN,OUT"),
    ],
)
def test_bad_price_flags_are_refused_in_one_line(tmp_path, dataset, flag, value, says):
    out = tmp_path / "out"
    proc = mmp("bench", "--dataset", dataset, f"{flag}={value}", "--out", out)
    assert proc.returncode == 2 and says in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not out.exists()


def test_a_price_of_minus_zero_is_shown_as_zero(dataset):
    counting = Counting()
    with FakeModelServer(responder=counting) as server:
        dry = mmp("bench", "--dataset", dataset, *model(server, vlm=False), "--llm-price=-0,-0.0", "--dry-run")
    assert dry.returncode == 0, dry.stderr
    assert "(price 0 in, 0 out per million tokens)" in dry.stdout and "-0" not in dry.stdout, dry.stdout


def test_a_dry_run_refuses_a_cache_path_as_the_run_does(tmp_path, dataset):
    """A FIFO, a device or a folder at --cache: the run refuses it (it is no
    cache file); its dry run said "no cache file yet" and counted every call."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    folder = tmp_path / "folder"
    folder.mkdir()
    with FakeModelServer(responder=Counting()) as server:
        for i, cache in enumerate((fifo, "/dev/zero", folder)):
            flags = ["bench", "--dataset", dataset, *model(server, vlm=False), "--limit", 2, "--cache", cache]
            dry = mmp(*flags, "--dry-run", env=no_key())
            real = mmp(*flags, "--out", tmp_path / f"out{i}", env=with_key())
            says = f"mmp: error: cache path {cache} is not a regular file"
            assert real.returncode == 2 and real.stderr.startswith(says), real.stderr
            assert dry.returncode == 2 and dry.stderr.strip() == real.stderr.strip(), dry.stdout + dry.stderr
            assert not (tmp_path / f"out{i}").exists()


@pytest.mark.parametrize(
    "table, says",
    [
        ("price_in = -1\nprice_out = 1\n", "providers.custom.price_in -1: a price is a number within 0..100000"),
        (
            'price_in = "cheap"\nprice_out = 1\n',
            "providers.custom.price_in 'cheap': a price is a number within 0..100000",
        ),
        ("price_in = nan\nprice_out = 1\n", "providers.custom.price_in nan: a price is a number within 0..100000"),
        ("price_in = 1\n", "providers.custom: price_in and price_out go together"),
    ],
)
def test_bad_prices_in_the_config_file_are_refused_in_one_line(tmp_path, dataset, table, says):
    config = tmp_path / "config.toml"
    config.write_text("[providers.custom]\n" + table)
    out = tmp_path / "out"
    proc = mmp("--config", config, "bench", "--dataset", dataset, "--dry-run", "--out", out)
    assert proc.returncode == 2 and says in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not out.exists()


def test_a_dry_run_refuses_what_the_run_refuses(tmp_path, dataset):
    full = tmp_path / "full"
    full.mkdir()
    (full / "notes.txt").write_text("mine")
    proc = mmp("bench", "--dataset", dataset, "--dry-run", "--out", full)
    assert proc.returncode == 2 and "folder is not empty" in proc.stderr
    proc = mmp("bench", "--dataset", dataset, "--dry-run", "--strict")
    assert proc.returncode == 2 and "--strict: level_1/query_9" in proc.stderr
    proc = mmp("bench", "--dataset", dataset, "--dry-run", "--resume", "--out", full)
    assert proc.returncode == 2 and "holds no run to resume" in proc.stderr
    proc = mmp("bench", "--dataset", dataset, "--dry-run", "--resume", "--out", tmp_path / "none")
    assert proc.returncode == 0, proc.stderr  # a run that does not exist yet would start there
    proc = mmp("bench", "--dataset", dataset)
    assert proc.returncode == 2 and "--out" in proc.stderr
    assert sorted(os.listdir(full)) == ["notes.txt"] and not (tmp_path / "none").exists()


def test_the_python_api_returns_a_typed_estimate(tmp_path, dataset):
    from mmp_astar.bench.estimate import Estimate, estimate

    with FakeModelServer(responder=Counting()) as server:
        est = estimate(
            str(dataset),
            "astar,llm-astar",
            llm="custom:fake",
            llm_base_url=server.base_url,
            llm_key_env=KEY_VAR,
            prices={"llm": (1.0, 2.0)},
        )
        assert server.requests == []
    assert isinstance(est, Estimate)
    (llm,) = est.stages
    assert (est.queries, est.to_run, est.skipped, llm.calls, llm.to_send) == (11, 10, {"start blocked": 1}, 10, 10)
    assert llm.cost_max_usd == pytest.approx((llm.prompt_tokens * 1.0 + 10 * 1024 * 2.0) / 1e6)


def test_the_python_api_takes_one_run_options(tmp_path, dataset):
    """estimate(..., options=RunOptions(...)) with a keyword beside it: the same
    count as test_the_python_api_returns_a_typed_estimate, for the limit given."""
    from mmp_astar.bench import RunOptions
    from mmp_astar.bench.estimate import estimate

    with FakeModelServer(responder=Counting()) as server:
        options = RunOptions(llm="custom:fake", llm_base_url=server.base_url, llm_key_env=KEY_VAR, limit=4)
        est = estimate(str(dataset), "astar,llm-astar", options=options, prices={"llm": (1.0, 2.0)})
        assert server.requests == []
    # The first 4 queries: level_1's query_1, query_2, query_9 (start blocked: skipped), level_2's query_1.
    (llm,) = est.stages
    assert (est.queries, est.to_run, est.skipped) == (4, 3, {"start blocked": 1})
    assert (llm.calls, llm.to_send, llm.price_in, llm.price_out) == (3, 3, 1.0, 2.0)
    with pytest.raises(TypeError, match=re.escape("estimate() got an unexpected keyword argument 'dry'")):
        estimate(str(dataset), options=options, dry=True)
