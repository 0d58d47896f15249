"""How `mmp bench` scales: threads against Dask (docs/scaling.md).

(a) search-bound: a generated scale set (5 levels x --per-level queries,
    51 x 31 up to 401 x 241), methods astar and mmp-astar on the offline
    providers. Queries/s with threads (1 and 2) and with a LocalCluster of 1
    and 2 worker processes; Dask's overhead per task = (Dask 1 process - threads
    1) wall time / queries.
(b) model-bound: the loopback fake model server (tests/support/model_server.py)
    answering every LLM call after --latency seconds, --model-queries queries,
    method llm-astar. Queries/s at concurrency 1, 8 and 32, with threads
    (--workers N) and on a Dask cluster of 2 worker processes x N/2 threads
    (--max-concurrency N), against the ideal N / latency.

Every figure is the wall time of one `mmp bench` process as a user runs it
(start-up included), and the run time it prints (start-up excluded).

    .venv/bin/python perf/bench_scale.py                   # both parts
    .venv/bin/python perf/bench_scale.py --part a --per-level 60
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mmp_astar.bench.datasets import load_dataset

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "support"))


def mmp(*args) -> tuple:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "mmp_astar.cli", *map(str, args)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"mmp {' '.join(map(str, args))} failed: {proc.stderr.strip()}")
    m = re.search(r" in ([0-9.]+) s ->", proc.stdout)
    return wall, float(m.group(1)) if m else float("nan")


def part_a(tmp: Path, per_level: int) -> None:
    data = tmp / "scale"
    mmp("gen", "--kind", "scale", "--per-level", per_level, "--seed", 1, "--out", data)
    n = 5 * per_level
    print(f"(a) search-bound: {n} queries, methods astar,mmp-astar, offline providers")
    print("| executor | processes/threads | wall s | run s | queries/s (run) |")
    print("|---|---|---|---|---|")
    results = {}
    for label, flags in (
        ("threads", ["--workers", 1]),
        ("threads", ["--workers", 2]),
        ("dask LocalCluster", ["--executor", "dask", "--workers", 1]),
        ("dask LocalCluster", ["--executor", "dask", "--workers", 2]),
    ):
        out = tmp / f"a-{label.split()[0]}-{flags[-1]}"
        wall, run = mmp("bench", "--dataset", data, "--methods", "astar,mmp-astar", "--out", out, *flags)
        results[(label, flags[-1])] = (wall, run)
        print(f"| {label} | {flags[-1]} | {wall:.2f} | {run:.2f} | {n / run:.0f} |")
    overhead = (results[("dask LocalCluster", 1)][1] - results[("threads", 1)][1]) / n * 1000
    print(f"\nDask overhead per task (1 process vs 1 thread, run time): {overhead:.2f} ms")


def part_b(tmp: Path, queries: int, latency: float) -> None:
    import distributed

    from model_server import FakeModelServer, chat_reply

    def respond(req):
        time.sleep(latency)
        return chat_reply("Generated Path: [[50, 30]]")

    data = tmp / "model"
    per_level = max(1, queries // 5)
    mmp("gen", "--kind", "complexity", "--per-level", per_level, "--seed", 2, "--out", data)
    n = 5 * per_level
    print(f"\n(b) model-bound: {n} queries, llm-astar, every LLM reply after {latency * 1000:.0f} ms (loopback)")
    print("| executor | concurrency | wall s | run s | queries/s (run) | ideal queries/s | share of ideal |")
    print("|---|---|---|---|---|---|---|")
    with FakeModelServer(responder=respond) as server:
        flags = [
            "bench",
            "--dataset",
            data,
            "--methods",
            "astar,llm-astar",
            "--llm",
            "custom:fake",
            "--llm-base-url",
            server.base_url,
            "--cache",
            "off",
        ]
        for c in (1, 8, 32):
            ideal = c / latency
            wall, run = mmp(*flags, "--out", tmp / f"b-threads-{c}", "--workers", c, "--max-concurrency", c)
            print(f"| threads | {c} | {wall:.2f} | {run:.2f} | {n / run:.1f} | {ideal:.0f} | {n / run / ideal:.0%} |")
            with distributed.LocalCluster(
                n_workers=2, threads_per_worker=max(1, c // 2), processes=True, dashboard_address=None, silence_logs=40
            ) as cluster:
                wall, run = mmp(
                    *flags,
                    "--out",
                    tmp / f"b-dask-{c}",
                    "--executor",
                    "dask",
                    "--scheduler",
                    cluster.scheduler_address,
                    "--max-concurrency",
                    c,
                )
            print(
                f"| dask (2 processes x {max(1, c // 2)} thread{'s' if c > 2 else ''}) | {c} | "
                f"{wall:.2f} | {run:.2f} | "
                f"{n / run:.1f} | {ideal:.0f} | {n / run / ideal:.0%} |"
            )


def part_tokens(tmp: Path) -> None:
    """Prompt sizes from our real templates (prompts.estimate_tokens, which errs high)."""
    from mmp_astar.guidance.prompts import estimate_tokens, render_llm_prompt, render_vlm_prompt

    sets = {}
    for kind in ("complexity", "scale"):
        mmp("gen", "--kind", kind, "--per-level", 4, "--seed", 1, "--out", tmp / f"t-{kind}")
        sets[f"generated {kind}"] = load_dataset(str(tmp / f"t-{kind}"))
    llm_astar = HERE.parent / "datasets" / "llm_astar" / "environment_50_30.json"  # shipped with the repo
    sets["LLM-A* 51 x 31"] = load_dataset(str(llm_astar))[:200]
    print("\n(tokens) LLM prompt tokens per query (estimate), mean / max")
    print("| set | queries | standard | cot | repe | VLM text prompt |")
    print("|---|---|---|---|---|---|")
    for name, items in sets.items():
        items = [it for it in items if not it.problem]
        cells = []
        for variant in ("standard", "cot", "repe"):
            toks = [estimate_tokens(render_llm_prompt(variant, it.scene, it.start, it.goal).text) for it in items]
            cells.append(f"{sum(toks) / len(toks):.0f} / {max(toks)}")
        vlm = estimate_tokens(render_vlm_prompt(4))
        print(f"| {name} | {len(items)} | " + " | ".join(cells) + f" | {vlm} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=["a", "b", "tokens", "both"], default="both")
    ap.add_argument("--per-level", type=int, default=60, help="(a) queries per scale level (5 levels)")
    ap.add_argument("--model-queries", type=int, default=200, help="(b) queries")
    ap.add_argument("--latency", type=float, default=0.2, help="(b) seconds before each model reply")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores; python {sys.version.split()[0]}")
    with tempfile.TemporaryDirectory() as tmp:
        if args.part in ("a", "both"):
            part_a(Path(tmp), args.per_level)
        if args.part in ("b", "both"):
            part_b(Path(tmp), args.model_queries, args.latency)
        if args.part in ("tokens", "both"):
            part_tokens(Path(tmp))


if __name__ == "__main__":
    main()
