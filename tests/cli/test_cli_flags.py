"""`mmp plan` and `mmp bench` define the flags they share once (cli.main's
_add_model_flags, _add_decay_flags, _add_search_flags,
_add_route_table_flag, _add_robot_flags): this proves the parsers did not change by it.

PLAN and BENCH below are data, not computed here: the listing of main's
parsers at commit 47da158, before those blocks were written, taken with the
``listing`` function below (per action, in parser order: option strings,
dest, default, choices, help, metavar, required, nargs, the type's name, the
action's class). Both parsers must give it unchanged: a flag renamed,
reordered, re-defaulted or re-worded breaks the SPEC section 9 contract or
the help text. Since then only help texts and metavars changed, when every
flag got a help line giving its default (the option strings, dests,
defaults, choices, types and order checked equal to the old listing), and
`mmp bench` gained `mmp plan`'s four robot flags (the same definitions,
without --costs).
"""

# ruff: noqa: E501  (the listing is one action a line)
from __future__ import annotations

import argparse

import pytest

from mmp_astar.cli.main import build_parser


def listing(command: str):
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return [
        (
            tuple(a.option_strings),
            a.dest,
            a.default,
            tuple(a.choices) if a.choices is not None else None,
            a.help,
            a.metavar,
            a.required,
            a.nargs,
            getattr(a.type, "__name__", None),
            type(a).__name__,
        )
        for a in sub.choices[command]._actions
    ]


# fmt: off
PLAN = [
    (('-h', '--help'), 'help', '==SUPPRESS==', None, 'show this help message and exit', None, False, 0, None, '_HelpAction'),
    (('--demo',), 'demo', False, None, 'plan the bundled demo scene (offline, no key)', None, False, 0, None, '_StoreTrueAction'),
    (('--map',), 'map', None, None, 'map file: LLM-A*/MMP-A* .json, MovingAI .map/.scen, .png/.pgm, ROS .yaml', None, False, None, None, '_StoreAction'),
    (('--map-index',), 'map_index', None, None, 'map inside an environment list (default 0)', None, False, None, '_index', '_StoreAction'),
    (('--query-index',), 'query_index', None, None, 'query in the file (counts across maps unless --map-index)', None, False, None, '_index', '_StoreAction'),
    (('--start',), 'start', None, None, "X,Y (default: the file's query; metres with --frame world)", None, False, None, None, '_StoreAction'),
    (('--goal',), 'goal', None, None, "X,Y (default: the file's query; metres with --frame world)", None, False, None, None, '_StoreAction'),
    (('--threshold',), 'threshold', 128, None, 'images: pixels darker than this gray level (1..255) are blocked (default 128)', None, False, None, 'int', '_StoreAction'),
    (('--frame',), 'frame', 'cell', ('cell', 'world'), "--start, --goal, --waypoints as cells X,Y (default) or metres in a ROS map's frame", None, False, None, None, '_StoreAction'),
    (('--unknown',), 'unknown', 'blocked', ('blocked', 'free'), 'ROS maps: unknown cells (default blocked)', None, False, None, None, '_StoreAction'),
    (('--method',), 'method', 'mmp-astar', None, "astar | llm-astar | mmp-astar (default) | corridor[:W][/ringN][/blockB]: A* of heuristic weight W (default 1) in the offline coarse guide's corridor of N rings (default 0) of B x B blocks (default 3), as in mmp bench --methods", 'METHOD', False, None, '_method_flag', '_StoreAction'),
    (('--compare',), 'compare', False, None, 'also run the other methods (implied by --demo)', None, False, 0, None, '_StoreTrueAction'),
    (('--alpha',), 'alpha', None, None, "decay factor in (0, 1] for mmp-astar (default 0.7, the paper's)", None, False, None, 'float', '_StoreAction'),
    (('--decay',), 'decay', None, ('per-switch', 'normalised', 'progress'), "how alpha decays as waypoints are reached (default per-switch: the paper's alpha^k; normalised is alpha^(k/n), progress by the share of the route covered)", None, False, None, None, '_StoreAction'),
    (('--llm',), 'llm', None, None, 'coarse (default) | none | oracle:KIND:RATE | PROVIDER:MODEL | replay:PROVIDER:MODEL', None, False, None, None, '_StoreAction'),
    (('--vlm',), 'vlm', None, None, 'clearance (default) | none | PROVIDER:MODEL | replay:PROVIDER:MODEL', None, False, None, None, '_StoreAction'),
    (('--waypoints',), 'waypoints', None, None, '"X,Y;X,Y": use these waypoints instead of an LLM', None, False, None, None, '_StoreAction'),
    (('--prompt',), 'prompt', None, ('standard', 'cot', 'repe'), 'LLM prompt variant (default standard)', None, False, None, None, '_StoreAction'),
    (('--include-size',), 'include_size', False, None, 'state the map size in the LLM prompt', None, False, 0, None, '_StoreTrueAction'),
    (('--llm-base-url',), 'llm_base_url', None, None, "OpenAI-compatible endpoint of the LLM stage, e.g. http://127.0.0.1:8080/v1 (default: base_url of [providers.NAME] in the config file, else the preset's for openai, ollama, vllm, llamacpp, ...)", 'URL', False, None, None, '_StoreAction'),
    (('--vlm-base-url',), 'vlm_base_url', None, None, "OpenAI-compatible endpoint of the VLM stage, e.g. http://127.0.0.1:8080/v1 (default: base_url of [providers.NAME] in the config file, else the preset's for openai, ollama, vllm, llamacpp, ...)", 'URL', False, None, None, '_StoreAction'),
    (('--api-key-env',), 'api_key_env', None, None, "name of the environment variable holding the API key (default: api_key_env of [providers.NAME] in the config file, else the preset's, e.g. OPENAI_API_KEY; keys never go in files or flags)", 'NAME', False, None, None, '_StoreAction'),
    (('--cache',), 'cache', None, None, 'response cache file, or off (default off)', None, False, None, None, '_StoreAction'),
    (('--cache-mode',), 'cache_mode', 'rw', ('rw', 'replay'), 'rw (default): replies are read from the cache and new ones stored; replay: read only, a reply not in the cache is an error and nothing goes to the network', None, False, None, None, '_StoreAction'),
    (('--vlm-size',), 'vlm_size', 768, None, 'VLM image long side in px (16..4096; default 768)', None, False, None, 'int', '_StoreAction'),
    (('--timeout',), 'timeout', None, None, 'seconds for one model call, retries included (default 300)', None, False, None, 'float', '_StoreAction'),
    (('--snap-radius',), 'snap_radius', 0, None, 'snap blocked waypoints to free cells within R (default 0: none)', None, False, None, 'int', '_StoreAction'),
    (('--heuristic',), 'heuristic', 'auto', ('euclidean', 'octile', 'manhattan', 'auto'), "h(s): auto (default: euclidean in reference mode and under --compat llm-astar, the paper's; with --mode fast manhattan under --diagonal never, octile otherwise), euclidean, octile, or manhattan (not admissible with diagonal steps)", None, False, None, None, '_StoreAction'),
    (('--diagonal',), 'diagonal', None, ('always', 'no-corner-cut', 'never'), "when a diagonal step is allowed: always (the target cell is free), no-corner-cut (both cells beside it too), never. Default: the map's convention, no-corner-cut for MovingAI .map/.scen (the rule of their optimal lengths), always for the other formats", None, False, None, None, '_StoreAction'),
    (('--compat',), 'compat', 'off', ('off', 'llm-astar'), 'llm-astar: reproduce the published LLM-A* code (zero-length barriers absent, its waypoint filter, f = g + 2h when no waypoint is left; docs/design.md section 5). Default off', None, False, None, None, '_StoreAction'),
    (('--mode',), 'mode', 'reference', ('reference', 'fast'), "reference (default: the paper's tie rule, counts comparable with its tables) or fast (deeper node first on f ties, stale pops skipped: the same A* path cost, far fewer expansions where f ties abound)", None, False, None, None, '_StoreAction'),
    (('--robot-radius',), 'robot_radius', None, None, "the robot's (inscribed) radius, metres on a map with a world frame, cells otherwise: cells within it of an obstacle are blocked, the band beyond costs more (Nav2's inflation); default none: every move costs its length", 'R', False, None, '_number', '_StoreAction'),
    (('--inflation-radius',), 'inflation_radius', None, None, "where the inflated costs end, metres on a map with a world frame, cells otherwise (default 0.55, Nav2's)", 'R', False, None, '_number', '_StoreAction'),
    (('--cost-scaling-factor',), 'cost_scaling_factor', None, None, 'how fast the cost falls beyond the robot radius (default 10)', 'K', False, None, '_number', '_StoreAction'),
    (('--cost-travel-multiplier',), 'cost_travel_multiplier', None, None, "a step costs its length x (1 + M c/252) in the band, or on a --costs image's value c (default 2, Smac 2D's)", 'M', False, None, '_number', '_StoreAction'),
    (('--costs',), 'costs', None, None, "a saved costmap as the travel costs, one value per map cell: an 8-bit .pgm or .png of Nav2's 0..255 (254 lethal and 253 inscribed block, 255 unknown as --unknown, 0 free costs 1, 1..252 cost 1 + M c/252), or a .npy of travel costs (>= 1, inf blocks); not with --robot-radius", 'FILE', False, None, None, '_StoreAction'),
    (('--max-operations',), 'max_operations', None, None, 'stop each search after N operations (heap pops): found false, stopped "operations" (default: no bound)', 'N', False, None, '_positive_int', '_StoreAction'),
    (('--time-limit',), 'time_limit', None, None, 'stop each search after SECONDS: found false, stopped "time" (default: no bound)', 'SECONDS', False, None, '_positive_seconds', '_StoreAction'),
    (('--route-table',), 'route_table', False, None, 'the offline guide (--llm coarse) builds an all-pairs route table per map: cheaper per query, but its build pays back only after about 1,400 queries on one map (default off)', None, False, 0, None, '_StoreTrueAction'),
    (('--out-image',), 'out_image', None, None, 'write a picture (.png)', None, False, None, None, '_StoreAction'),
    (('--json',), 'json', False, None, 'print one JSON object', None, False, 0, None, '_StoreTrueAction'),
]
BENCH = [
    (('-h', '--help'), 'help', '==SUPPRESS==', None, 'show this help message and exit', None, False, 0, None, '_HelpAction'),
    (('--dataset',), 'dataset', None, None, 'folder of query files, LLM-A* .json list, or MovingAI .scen', None, True, None, None, '_StoreAction'),
    (('--methods',), 'methods', 'astar,llm-astar,mmp-astar', None, 'comma list of astar, llm-astar, mmp-astar[@A][/DECAY][/wpN], wastar:W, corridor[:W][/ringN][/blockB], llm-only, llm-vlm-only (llm-astar and mmp-astar also /wpN|/wpall); A:B:C sweeps alpha or W (default astar,llm-astar,mmp-astar)', None, False, None, None, '_StoreAction'),
    (('--alpha',), 'alpha', None, None, "mmp-astar decay factor (default 0.7, the paper's)", None, False, None, 'float', '_StoreAction'),
    (('--alpha-sweep',), 'alpha_sweep', False, None, 'every mmp-astar method that names no alpha (mmp-astar, mmp-astar/wp2, ...) at alpha 0.1 ... 0.9 and 1.0; one that names one (mmp-astar@0.5) is not swept', None, False, 0, None, '_StoreTrueAction'),
    (('--decay',), 'decay', None, ('per-switch', 'normalised', 'progress'), "decay schedule of mmp-astar rows that name none (default per-switch, the paper's alpha^k; mmp-astar@A/SCHEDULE names one, e.g. mmp-astar@0.9/normalised)", None, False, None, None, '_StoreAction'),
    (('--pareto',), 'pareto', False, None, 'add the Pareto preset: weighted A* over w, mmp-astar over alpha, schedule and waypoint count', None, False, 0, None, '_StoreTrueAction'),
    (('--llm',), 'llm', None, None, 'as for plan (default coarse)', None, False, None, None, '_StoreAction'),
    (('--vlm',), 'vlm', None, None, 'as for plan (default clearance)', None, False, None, None, '_StoreAction'),
    (('--prompt',), 'prompt', None, ('standard', 'cot', 'repe'), 'LLM prompt variant (default standard)', None, False, None, None, '_StoreAction'),
    (('--include-size',), 'include_size', False, None, 'state the map size in the LLM prompt', None, False, 0, None, '_StoreTrueAction'),
    (('--llm-base-url',), 'llm_base_url', None, None, "OpenAI-compatible endpoint of the LLM stage, e.g. http://127.0.0.1:8080/v1 (default: base_url of [providers.NAME] in the config file, else the preset's for openai, ollama, vllm, llamacpp, ...)", 'URL', False, None, None, '_StoreAction'),
    (('--vlm-base-url',), 'vlm_base_url', None, None, "OpenAI-compatible endpoint of the VLM stage, e.g. http://127.0.0.1:8080/v1 (default: base_url of [providers.NAME] in the config file, else the preset's for openai, ollama, vllm, llamacpp, ...)", 'URL', False, None, None, '_StoreAction'),
    (('--api-key-env',), 'api_key_env', None, None, "name of the environment variable holding the API key (default: api_key_env of [providers.NAME] in the config file, else the preset's, e.g. OPENAI_API_KEY; keys never go in files or flags)", 'NAME', False, None, None, '_StoreAction'),
    (('--cache',), 'cache', None, None, 'response cache (default OUT/responses.sqlite for model providers)', None, False, None, None, '_StoreAction'),
    (('--cache-mode',), 'cache_mode', 'rw', ('rw', 'replay'), 'rw (default): replies are read from the cache and new ones stored; replay: read only, a reply not in the cache is an error and nothing goes to the network', None, False, None, None, '_StoreAction'),
    (('--vlm-size',), 'vlm_size', 768, None, 'VLM image long side in px (16..4096; default 768)', None, False, None, 'int', '_StoreAction'),
    (('--timeout',), 'timeout', None, None, 'seconds for one model call, retries included (default 300)', None, False, None, 'float', '_StoreAction'),
    (('--heuristic',), 'heuristic', 'auto', ('euclidean', 'octile', 'manhattan', 'auto'), "h(s): auto (default: euclidean in reference mode and under --compat llm-astar, the paper's; with --mode fast manhattan under --diagonal never, octile otherwise), euclidean, octile, or manhattan (not admissible with diagonal steps)", None, False, None, None, '_StoreAction'),
    (('--diagonal',), 'diagonal', None, ('always', 'no-corner-cut', 'never'), "when a diagonal step is allowed: always (the target cell is free), no-corner-cut (both cells beside it too), never. Default: the map's convention, no-corner-cut for MovingAI .map/.scen (the rule of their optimal lengths), always for the other formats", None, False, None, None, '_StoreAction'),
    (('--compat',), 'compat', 'off', ('off', 'llm-astar'), 'llm-astar: reproduce the published LLM-A* code (zero-length barriers absent, its waypoint filter, f = g + 2h when no waypoint is left; docs/design.md section 5). Default off', None, False, None, None, '_StoreAction'),
    (('--mode',), 'mode', 'reference', ('reference', 'fast'), "reference (default: the paper's tie rule, counts comparable with its tables) or fast (deeper node first on f ties, stale pops skipped: the same A* path cost, far fewer expansions where f ties abound)", None, False, None, None, '_StoreAction'),
    (('--robot-radius',), 'robot_radius', None, None, "the robot's (inscribed) radius, metres on a map with a world frame, cells otherwise: cells within it of an obstacle are blocked, the band beyond costs more (Nav2's inflation); default none: every move costs its length", 'R', False, None, '_number', '_StoreAction'),
    (('--inflation-radius',), 'inflation_radius', None, None, "where the inflated costs end, metres on a map with a world frame, cells otherwise (default 0.55, Nav2's)", 'R', False, None, '_number', '_StoreAction'),
    (('--cost-scaling-factor',), 'cost_scaling_factor', None, None, 'how fast the cost falls beyond the robot radius (default 10)', 'K', False, None, '_number', '_StoreAction'),
    (('--cost-travel-multiplier',), 'cost_travel_multiplier', None, None, "a step costs its length x (1 + M c/252) in the band (default 2, Smac 2D's)", 'M', False, None, '_number', '_StoreAction'),
    (('--workers',), 'workers', 1, None, 'threads, or worker processes of a local Dask cluster (default 1; at most 256, each Dask worker is a process of about 65 MB)', None, False, None, 'int', '_StoreAction'),
    (('--executor',), 'executor', 'threads', ('threads', 'dask'), 'where queries run: a thread pool here (default) or a Dask cluster (pip install .[dask])', None, False, None, None, '_StoreAction'),
    (('--scheduler',), 'scheduler', None, None, 'tcp://HOST:PORT (or tls://) of a running Dask scheduler, which must answer within 30 s ($MMP_DASK_CONNECT_TIMEOUT) (default $MMP_DASK_SCHEDULER; none: a LocalCluster of --workers processes)', None, False, None, None, '_StoreAction'),
    (('--max-concurrency',), 'max_concurrency', None, None, 'model calls in flight per endpoint (across the whole cluster with dask; 1..1024; default 4)', None, False, None, 'int', '_StoreAction'),
    (('--route-table',), 'route_table', False, None, 'the offline guide (--llm coarse) builds an all-pairs route table per map: cheaper per query, but its build pays back only after about 1,400 queries on one map (default off)', None, False, 0, None, '_StoreTrueAction'),
    (('--limit',), 'limit', None, None, 'only the first N queries (default: all)', None, False, None, 'int', '_StoreAction'),
    (('--out',), 'out', None, None, 'output folder for results.jsonl, report.md, results.csv, plots (required unless --dry-run)', None, False, None, None, '_StoreAction'),
    (('--dry-run',), 'dry_run', False, None, 'say what the run would send (calls per stage, cache hits, prompt and completion tokens, cost where a price is set) and send nothing, write nothing; needs no key. --out is optional: with --resume, its finished queries are left out', None, False, 0, None, '_StoreTrueAction'),
    (('--llm-price',), 'llm_price', None, None, 'USD per million prompt and completion tokens of the LLM stage, for the cost in report.md, summary.json and --dry-run (default: price_in, price_out of [providers.NAME] in the config file)', 'IN,OUT', False, None, '_price', '_StoreAction'),
    (('--vlm-price',), 'vlm_price', None, None, 'the same for the VLM stage', 'IN,OUT', False, None, '_price', '_StoreAction'),
    (('--force',), 'force', False, None, "start over in a non-empty --out (replaces only bench's own files; keeps the reply cache)", None, False, 0, None, '_StoreTrueAction'),
    (('--resume',), 'resume', False, None, 'continue the run in --out: skip finished queries (the settings must be the same); an --out that does not exist yet or is empty starts the run', None, False, 0, None, '_StoreTrueAction'),
    (('--strict',), 'strict', False, None, 'stop at the first query that cannot be planned (exit 2) instead of reporting it', None, False, 0, None, '_StoreTrueAction'),
    (('--max-failed-calls',), 'max_failed_calls', 0.1, None, 'exit 1 (after writing every row) when a model stage failed on more than this share of its queries (default 0.1; 1 never). --strict is about bad input, this about models', 'SHARE', False, None, 'float', '_StoreAction'),
    (('--log-samples',), 'log_samples', 'on', ('off', 'on', 'full'), 'what the models said, per query and model stage, to OUT/samples.jsonl: on (default: reply, tokens, prompt hash, outcome, waypoints), full (also the prompt text and the VLM images under OUT/samples/), off (none)', None, False, None, None, '_StoreAction'),
    (('--robustness',), 'robustness', False, None, 'synthetic waypoint oracles with growing error (displaced, deadend, shuffled) in the LLM slot', None, False, 0, None, '_StoreTrueAction'),
]
# fmt: on


@pytest.mark.parametrize("command, expected", [("plan", PLAN), ("bench", BENCH)])
def test_the_shared_flags_are_those_of_main(command, expected):
    got = listing(command)
    assert [row[0] for row in got] == [row[0] for row in expected]  # the flags, in order: a short diff first
    for row, want in zip(got, expected):
        assert row == want


def test_the_shared_flags_parse_alike():
    """The flags both commands have parse to the same values in both (what
    the shared blocks are for); the help texts may differ."""
    parser = build_parser()
    line = [
        "--llm", "custom:m", "--vlm", "none", "--prompt", "cot", "--include-size", "--llm-base-url", "http://127.0.0.1:9",
        "--vlm-base-url", "http://127.0.0.1:8", "--api-key-env", "K", "--cache", "c.sqlite", "--cache-mode", "replay",
        "--vlm-size", "512", "--timeout", "30", "--heuristic", "octile", "--diagonal", "never", "--compat", "llm-astar",
        "--route-table", "--alpha", "0.5", "--decay", "progress", "--mode", "fast",
        "--robot-radius", "1.5", "--inflation-radius", "4", "--cost-scaling-factor", "0.5", "--cost-travel-multiplier", "3",
    ]  # fmt: skip
    plan = vars(parser.parse_args(["plan", "--demo", *line]))
    bench = vars(parser.parse_args(["bench", "--dataset", "d", *line]))
    shared = sorted(set(plan) & set(bench) - {"command", "func"})
    assert shared == sorted(
        "llm vlm prompt include_size llm_base_url vlm_base_url api_key_env cache cache_mode vlm_size timeout "
        "heuristic diagonal compat mode route_table alpha decay debug config "
        "robot_radius inflation_radius cost_scaling_factor cost_travel_multiplier".split()
    )
    assert {k: plan[k] for k in shared} == {k: bench[k] for k in shared}
    assert (plan["vlm_size"], plan["timeout"], plan["alpha"], plan["diagonal"]) == (512, 30.0, 0.5, "never")
