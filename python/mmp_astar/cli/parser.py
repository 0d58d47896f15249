"""The ``mmp`` command's parser (docs/design.md section 9): its flags, their
help and their argparse types. Each command's flags are grouped as a reader
looks for them: the map and query, the method, the model stages, the run's
bounds and workers, the output. cli/main.py gives each command its handler
(cli/plan.py, cli/render.py, cli/bench.py).
"""

from __future__ import annotations

import argparse
import math
from typing import Callable, Dict, Optional, Tuple

from ..errors import InputError


def one_line(text: str, limit: int = 400) -> str:
    """``text`` safe for one terminal line: control characters (newlines, ANSI
    escapes from a file or map name) shown escaped, at most ``limit`` characters."""
    out = "".join(c if c.isprintable() else ascii(c)[1:-1] for c in str(text)[: 4 * limit])
    return out if len(out) <= limit else out[: limit - 3] + "..."


def _index(text: str) -> int:
    """An argparse type for --map-index / --query-index: the same range as
    mmp_plan (a non-negative 64-bit integer), so a huge value is a one-line
    error, not an overflow in the core's binding."""
    try:
        if not text.strip().isascii():  # int() reads other scripts' digits; mmp_plan does not
            raise ValueError
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a non-negative integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"'{text}' is not a non-negative integer")
    if value >= 2**63:
        raise argparse.ArgumentTypeError(f"'{text}' is too large")
    return value


def _ascii_number(kind):
    """An argparse type: ``kind(text)`` for ASCII text only (Python's int()
    and float() also read other scripts' digits, which mmp_plan refuses)."""

    def parse(text: str):
        if not text.strip().isascii():
            raise ValueError(text)
        return kind(text)

    parse.__name__ = kind.__name__  # argparse's "invalid float value: ..."
    return parse


def _price(text: str) -> Tuple[float, float]:
    """An argparse type for --llm-price / --vlm-price: IN,OUT in USD per million tokens."""
    from ..bench.metrics import check_price

    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        values = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: give IN,OUT, the USD per million prompt and completion tokens (e.g. 0.15,0.60)"
        ) from None
    try:
        return check_price(values[0], "price in"), check_price(values[1], "price out")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


PLAN_METHOD_NAMES = "astar, llm-astar, mmp-astar, corridor[:W][/ringN][/blockB]"


def plan_method(text: str, *, alpha: Optional[float] = None, decay: Optional[str] = None):
    """``--method``'s one method: astar, llm-astar, mmp-astar (``alpha`` /
    ``decay``: mmp-astar's, the paper's when None), or the block corridor
    ``corridor[:W][/ringN][/blockB]`` read by the bench grammar's own parser
    (bench/methods.py; design.md section 5.8), named as the bench names it. A
    sweep or a list names more than one method: refused (that is mmp bench)."""
    from ..bench.methods import parse_methods
    from ..guidance.planner import CORRIDOR, DEFAULT_ALPHA, DEFAULT_DECAY, METHODS, Method

    if text in METHODS:
        return Method(
            text,
            text,
            alpha=(DEFAULT_ALPHA if alpha is None else alpha) if text == "mmp-astar" else 1.0,
            decay=decay or DEFAULT_DECAY,
        )
    head = text.split("/")[0]
    if head.partition(":")[0] != CORRIDOR:  # "corridorX", "corridor,astar": no spelling of the corridor
        raise InputError(f"method {text!r} is not one of {PLAN_METHOD_NAMES}")
    methods = parse_methods(text, alpha=DEFAULT_ALPHA, sweep=False)
    if len(methods) > 1 or "," in text or head.count(":") > 1:
        named = ", ".join(m.name for m in methods)
        raise InputError(
            f"method {text!r} is a sweep or a list ({named}): mmp plan --method runs one method, "
            "corridor[:W][/ringN][/blockB] with one weight W (mmp bench --methods runs sweeps)"
        )
    return methods[0]


def _method_flag(text: str) -> str:
    """An argparse type for --method: the method's name (``plan_method``);
    a bad spelling is a one-line usage error."""
    try:
        return plan_method(text).name
    except InputError as exc:
        raise argparse.ArgumentTypeError(one_line(str(exc), 2000)) from None


COMPAT_HELP = (
    "llm-astar: reproduce the published LLM-A* code (zero-length barriers absent, its waypoint "
    "filter, f = g + 2h when no waypoint is left; docs/design.md section 5). Default off"
)


MODE_HELP = (
    "reference (default: the paper's tie rule, counts comparable with its tables) or fast (deeper node "
    "first on f ties, stale pops skipped: the same A* path cost, far fewer expansions where f ties abound)"
)
MAX_OPERATIONS_HELP = (
    'stop each search after N operations (heap pops): found false, stopped "operations" (default: no bound)'
)
TIME_LIMIT_HELP = 'stop each search after SECONDS: found false, stopped "time" (default: no bound)'
HEURISTIC_HELP = (
    "h(s): auto (default: euclidean in reference mode and under --compat llm-astar, the paper's; with "
    "--mode fast manhattan under --diagonal never, octile otherwise), euclidean, octile, or manhattan "
    "(not admissible with diagonal steps)"
)
DIAGONAL_HELP = (
    "when a diagonal step is allowed: always (the target cell is free), no-corner-cut (both cells "
    "beside it too), never. Default: the map's convention, no-corner-cut for MovingAI .map/.scen "
    "(the rule of their optimal lengths), always for the other formats"
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_query_flags(p) -> None:
    p.add_argument("--map", help="map file: LLM-A*/MMP-A* .json, MovingAI .map/.scen, .png/.pgm, ROS .yaml")
    p.add_argument("--map-index", type=_index, help="map inside an environment list (default 0)")
    p.add_argument("--query-index", type=_index, help="query in the file (counts across maps unless --map-index)")
    p.add_argument("--start", help="X,Y (default: the file's query; metres with --frame world)")
    p.add_argument("--goal", help="X,Y (default: the file's query; metres with --frame world)")
    p.add_argument(
        "--threshold",
        type=_ascii_number(int),
        default=128,
        help="images: pixels darker than this gray level (1..255) are blocked (default 128)",
    )
    p.add_argument(
        "--frame",
        choices=["cell", "world"],
        default="cell",
        help="--start, --goal, --waypoints as cells X,Y (default) or metres in a ROS map's frame",
    )
    p.add_argument(
        "--unknown", choices=["blocked", "free"], default="blocked", help="ROS maps: unknown cells (default blocked)"
    )


ROUTE_TABLE_HELP = (
    "the offline guide (--llm coarse) builds an all-pairs route table per map: cheaper per query, "
    "but its build pays back only after about 1,400 queries on one map (default off)"
)


BASE_URL_HELP = (
    "OpenAI-compatible endpoint of the {stage} stage, e.g. http://127.0.0.1:8080/v1 (default: base_url of "
    "[providers.NAME] in the config file, else the preset's for openai, ollama, vllm, llamacpp, ...)"
)
API_KEY_ENV_HELP = (
    "name of the environment variable holding the API key (default: api_key_env of [providers.NAME] in the "
    "config file, else the preset's, e.g. OPENAI_API_KEY; keys never go in files or flags)"
)
CACHE_MODE_HELP = (
    "rw (default): replies are read from the cache and new ones stored; replay: read only, a reply "
    "not in the cache is an error and nothing goes to the network"
)

# The flags `mmp plan` and `mmp bench` share, each defined once; the help
# texts the two commands word differently are given by the caller.


def _add_decay_flags(p, *, alpha_help: str, decay_help: str, alpha_sweep_help: Optional[str] = None) -> None:
    """--alpha, --alpha-sweep (with its help), --decay (design.md section 5.7)."""
    from ..search import DECAYS

    p.add_argument("--alpha", type=_ascii_number(float), default=None, help=alpha_help)
    if alpha_sweep_help is not None:
        p.add_argument("--alpha-sweep", action="store_true", help=alpha_sweep_help)
    p.add_argument("--decay", choices=list(DECAYS), default=None, help=decay_help)


def _add_model_flags(
    p,
    *,
    llm_help: str,
    vlm_help: str,
    cache_help: str,
    waypoints_help: Optional[str] = None,
) -> None:
    """The model stages and their clients (design.md sections 6 to 8): --llm,
    --vlm, --waypoints (with its help: waypoints in the LLM's stead; None:
    no such flag), the prompt, the endpoints, the key's variable, the
    response cache, the VLM image size and the call timeout."""
    from .config import PROMPTS

    p.add_argument("--llm", help=llm_help)
    p.add_argument("--vlm", help=vlm_help)
    if waypoints_help is not None:
        p.add_argument("--waypoints", help=waypoints_help)
    p.add_argument("--prompt", choices=list(PROMPTS), help="LLM prompt variant (default standard)")
    p.add_argument("--include-size", action="store_true", help="state the map size in the LLM prompt")
    p.add_argument("--llm-base-url", metavar="URL", help=BASE_URL_HELP.format(stage="LLM"))
    p.add_argument("--vlm-base-url", metavar="URL", help=BASE_URL_HELP.format(stage="VLM"))
    p.add_argument("--api-key-env", metavar="NAME", help=API_KEY_ENV_HELP)
    p.add_argument("--cache", default=None, help=cache_help)
    p.add_argument("--cache-mode", choices=["rw", "replay"], default="rw", help=CACHE_MODE_HELP)
    p.add_argument("--vlm-size", type=int, default=768, help="VLM image long side in px (16..4096; default 768)")
    p.add_argument("--timeout", type=float, help="seconds for one model call, retries included (default 300)")


def _add_search_flags(p) -> None:
    """--heuristic, --diagonal, --compat, --mode (design.md section 5)."""
    from ..options import DEFAULT_HEURISTIC
    from ..search import COMPAT_MODES, DIAGONALS, HEURISTICS, MODES

    p.add_argument("--heuristic", choices=list(HEURISTICS), default=DEFAULT_HEURISTIC, help=HEURISTIC_HELP)
    p.add_argument("--diagonal", choices=list(DIAGONALS), default=None, help=DIAGONAL_HELP)
    p.add_argument("--compat", choices=list(COMPAT_MODES), default="off", help=COMPAT_HELP)
    p.add_argument("--mode", choices=list(MODES), default="reference", help=MODE_HELP)


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
    return v


def _positive_seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds > 0")
    return v


def _add_bound_flags(p) -> None:
    """--max-operations, --time-limit: the search's bounds (design.md section 5.3)."""
    p.add_argument("--max-operations", type=_positive_int, default=None, metavar="N", help=MAX_OPERATIONS_HELP)
    p.add_argument("--time-limit", type=_positive_seconds, default=None, metavar="SECONDS", help=TIME_LIMIT_HELP)


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _add_robot_flags(p, costs_file: bool = True) -> None:
    """--robot-radius and Nav2's inflation parameters (design.md section 14):
    the map inflated into the search's travel costs, or (``costs_file``:
    mmp plan's) --costs, a saved costmap (cli/robot.py); mmp bench takes the
    four of them and checks them as mmp plan does (robot.check_robot)."""
    from ..robot import NAV2_DEFAULTS

    unit = "metres on a map with a world frame, cells otherwise"
    p.add_argument(
        "--robot-radius",
        type=_number,
        default=None,
        metavar="R",
        help=f"the robot's (inscribed) radius, {unit}: cells within it of an obstacle are blocked, the band "
        "beyond costs more (Nav2's inflation); default none: every move costs its length",
    )
    p.add_argument(
        "--inflation-radius",
        type=_number,
        default=None,
        metavar="R",
        help=f"where the inflated costs end, {unit} (default {NAV2_DEFAULTS['inflation_radius']:g}, Nav2's)",
    )
    p.add_argument(
        "--cost-scaling-factor",
        type=_number,
        default=None,
        metavar="K",
        help=f"how fast the cost falls beyond the robot radius (default {NAV2_DEFAULTS['cost_scaling_factor']:g})",
    )
    p.add_argument(
        "--cost-travel-multiplier",
        type=_number,
        default=None,
        metavar="M",
        help="a step costs its length x (1 + M c/252) in the band"
        + (", or on a --costs image's value c" if costs_file else "")
        + f" (default {NAV2_DEFAULTS['cost_travel_multiplier']:g}, Smac 2D's)",
    )
    if not costs_file:
        return
    p.add_argument(
        "--costs",
        default=None,
        metavar="FILE",
        help="a saved costmap as the travel costs, one value per map cell: an 8-bit .pgm or .png of Nav2's "
        "0..255 (254 lethal and 253 inscribed block, 255 unknown as --unknown, 0 free costs 1, 1..252 cost "
        "1 + M c/252), or a .npy of travel costs (>= 1, inf blocks); not with --robot-radius",
    )


def _add_route_table_flag(p) -> None:
    p.add_argument("--route-table", action="store_true", help=ROUTE_TABLE_HELP)


GROUPS = {
    "map": ("map and query", "the map file and the query in it"),
    "method": ("method", "the planner and its search settings (docs/design.md section 5)"),
    "models": ("models", "the LLM and VLM stages and their clients (docs/design.md sections 6 to 8)"),
    "robot": (
        "robot",
        "the robot's size: the map inflated into travel costs, or a saved costmap (docs/design.md section 14)",
    ),
    "bench robot": (
        "robot",
        "the robot's size: every map of the dataset inflated into travel costs (docs/design.md section 14)",
    ),
    "run": ("run", "bounds, workers and what ends a run"),
    "output": ("output", "what is written and printed"),
}


def _groups(p, *names: str) -> Dict[str, argparse._ArgumentGroup]:
    """The command's argument groups, in the order given (--help shows them so)."""
    return {name: p.add_argument_group(*GROUPS[name]) for name in names}


GEN_KINDS = {
    "complexity": "level_1..level_5: one seeded wall layout, thinned from 12-13 clusters (level 5) to at least 3",
    "scale": "scale_1..scale_5: the level-5 layout at 30 x 50, 60 x 100, 120 x 200, 180 x 300, 240 x 400 "
    "cells, the same start/goal pairs at every size",
    "irregular": "level_1..level_5: the complexity maps plus 5-7 circles and star-shaped polygons in open space",
}


def build_parser(handlers: Dict[str, Callable[..., int]]) -> argparse.ArgumentParser:
    """The parser of every command; ``handlers[command]`` becomes its ``func``."""
    from .. import __version__
    from ..bench.methods import METHOD_NAMES
    from ..guidance.planner import CORRIDOR_BLOCK, CORRIDOR_RING, DEFAULT_ALPHA, DEFAULT_DECAY

    alpha_default, decay_default = f"{DEFAULT_ALPHA:g}", DEFAULT_DECAY
    parser = _Parser(prog="mmp", description="MMP-A*: LLM/VLM-guided A* path planning")
    parser.add_argument("--version", action="version", version=f"mmp {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument("--config", help="TOML settings file (default $MMP_CONFIG or ~/.config/mmp/config.toml)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("plan", help="plan one query")
    g = _groups(p, "map", "method", "models", "robot", "run", "output")
    g["map"].add_argument("--demo", action="store_true", help="plan the bundled demo scene (offline, no key)")
    _add_query_flags(g["map"])
    g["method"].add_argument(
        "--method",
        type=_method_flag,
        default="mmp-astar",
        metavar="METHOD",
        help="astar | llm-astar | mmp-astar (default) | corridor[:W][/ringN][/blockB]: A* of heuristic weight W "
        f"(default 1) in the offline coarse guide's corridor of N rings (default {CORRIDOR_RING}) of B x B blocks "
        f"(default {CORRIDOR_BLOCK}), as in mmp bench --methods",
    )
    g["method"].add_argument("--compare", action="store_true", help="also run the other methods (implied by --demo)")
    _add_decay_flags(
        g["method"],
        alpha_help=f"decay factor in (0, 1] for mmp-astar (default {alpha_default}, the paper's)",
        decay_help=f"how alpha decays as waypoints are reached (default {decay_default}: the paper's alpha^k; "
        "normalised is alpha^(k/n), progress by the share of the route covered)",
    )
    _add_model_flags(
        g["models"],
        llm_help="coarse (default) | none | oracle:KIND:RATE | PROVIDER:MODEL | replay:PROVIDER:MODEL",
        vlm_help="clearance (default) | none | PROVIDER:MODEL | replay:PROVIDER:MODEL",
        waypoints_help='"X,Y;X,Y": use these waypoints instead of an LLM',
        cache_help="response cache file, or off (default off)",
    )
    g["models"].add_argument(
        "--snap-radius", type=int, default=0, help="snap blocked waypoints to free cells within R (default 0: none)"
    )
    _add_search_flags(g["method"])
    _add_robot_flags(g["robot"])
    _add_bound_flags(g["run"])
    _add_route_table_flag(g["run"])
    g["output"].add_argument("--out-image", help="write a picture (.png)")
    g["output"].add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=handlers["plan"])

    p = sub.add_parser("render", help="draw what the VLM sees")
    g = _groups(p, "map", "output")
    _add_query_flags(g["map"])
    g["map"].add_argument("--waypoints", help='"X,Y;X,Y" candidate waypoints (numbered stars)')
    g["output"].add_argument(
        "--kind",
        choices=["clean", "waypoints"],
        help="which of the two VLM images: the map alone, or with the numbered candidates "
        "(default waypoints when --waypoints is given, else clean)",
    )
    g["output"].add_argument("--out", required=True, help="output .png")
    g["output"].add_argument("--size", type=int, default=768, help="long side in px (16..8192; default 768)")
    g["output"].add_argument("--ticks", action="store_true", help="coordinate ticks and a light grid")
    p.set_defaults(func=handlers["render"])

    kinds = "; ".join(f"{k}: {v}" for k, v in GEN_KINDS.items())
    p = sub.add_parser(
        "gen",
        help="generate a dataset of query files",
        description=f"Generate a seeded dataset: OUT/<group>/query_<M>.json and OUT/manifest.json. Kinds: {kinds}.",
    )
    g = _groups(p, "map", "output")
    g["map"].add_argument("--kind", choices=list(GEN_KINDS), required=True, help=f"the dataset: {kinds}")
    g["map"].add_argument("--per-level", type=int, required=True, help="queries (start/goal pairs) per level")
    g["map"].add_argument("--seed", type=int, required=True, help="random seed: the same seed writes the same files")
    g["output"].add_argument("--out", required=True, help="output folder (must be empty unless --force)")
    g["output"].add_argument(
        "--force", action="store_true", help="write into a non-empty --out, replacing only gen's own files"
    )
    g["output"].add_argument("--json", action="store_true", help="print the manifest as one JSON object")
    p.set_defaults(func=handlers["gen"])

    p = sub.add_parser("bench", help="run methods on a dataset and report the paper's metrics")
    g = _groups(p, "map", "method", "models", "bench robot", "run", "output")
    g["map"].add_argument(
        "--dataset", required=True, help="folder of query files, LLM-A* .json list, or MovingAI .scen"
    )
    g["method"].add_argument(
        "--methods",
        default="astar,llm-astar,mmp-astar",
        help=f"comma list of {METHOD_NAMES} (llm-astar and mmp-astar also /wpN|/wpall); A:B:C sweeps "
        "alpha or W (default astar,llm-astar,mmp-astar)",
    )
    _add_decay_flags(
        g["method"],
        alpha_help=f"mmp-astar decay factor (default {alpha_default}, the paper's)",
        alpha_sweep_help="every mmp-astar method that names no alpha (mmp-astar, mmp-astar/wp2, ...) at alpha "
        "0.1 ... 0.9 and 1.0; one that names one (mmp-astar@0.5) is not swept",
        decay_help=f"decay schedule of mmp-astar rows that name none (default {decay_default}, the paper's alpha^k; "
        "mmp-astar@A/SCHEDULE names one, e.g. mmp-astar@0.9/normalised)",
    )
    g["method"].add_argument(
        "--pareto",
        action="store_true",
        help="add the Pareto preset: weighted A* over w, mmp-astar over alpha, schedule and waypoint count",
    )
    _add_model_flags(
        g["models"],
        llm_help="as for plan (default coarse)",
        vlm_help="as for plan (default clearance)",
        cache_help="response cache (default OUT/responses.sqlite for model providers)",
    )
    _add_search_flags(g["method"])
    _add_robot_flags(g["bench robot"], costs_file=False)
    g["run"].add_argument(
        "--workers",
        type=int,
        default=1,
        help="threads, or worker processes of a local Dask cluster (default 1; at most 256, "
        "each Dask worker is a process of about 65 MB)",
    )
    g["run"].add_argument(
        "--executor",
        choices=["threads", "dask"],
        default="threads",
        help="where queries run: a thread pool here (default) or a Dask cluster (pip install .[dask])",
    )
    g["run"].add_argument(
        "--scheduler",
        default=None,
        help="tcp://HOST:PORT (or tls://) of a running Dask scheduler, which must answer within "
        "30 s ($MMP_DASK_CONNECT_TIMEOUT) (default $MMP_DASK_SCHEDULER; "
        "none: a LocalCluster of --workers processes)",
    )
    g["models"].add_argument(
        "--max-concurrency",
        type=int,
        default=None,
        help="model calls in flight per endpoint (across the whole cluster with dask; 1..1024; default 4)",
    )
    _add_route_table_flag(g["run"])
    g["map"].add_argument("--limit", type=int, help="only the first N queries (default: all)")
    g["output"].add_argument(
        "--out",
        help="output folder for results.jsonl, report.md, results.csv, plots (required unless --dry-run)",
    )
    g["run"].add_argument(
        "--dry-run",
        action="store_true",
        help="say what the run would send (calls per stage, cache hits, prompt and completion tokens, cost "
        "where a price is set) and send nothing, write nothing; needs no key. --out is optional: with "
        "--resume, its finished queries are left out",
    )
    g["models"].add_argument(
        "--llm-price",
        type=_price,
        metavar="IN,OUT",
        help="USD per million prompt and completion tokens of the LLM stage, for the cost in report.md, "
        "summary.json and --dry-run (default: price_in, price_out of [providers.NAME] in the config file)",
    )
    g["models"].add_argument("--vlm-price", type=_price, metavar="IN,OUT", help="the same for the VLM stage")
    g["output"].add_argument(
        "--force",
        action="store_true",
        help="start over in a non-empty --out (replaces only bench's own files; keeps the reply cache)",
    )
    g["run"].add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out: skip finished queries (the settings must be the same); "
        "an --out that does not exist yet or is empty starts the run",
    )
    g["run"].add_argument(
        "--strict",
        action="store_true",
        help="stop at the first query that cannot be planned (exit 2) instead of reporting it",
    )
    g["models"].add_argument(
        "--max-failed-calls",
        type=float,
        default=0.1,
        metavar="SHARE",
        help="exit 1 (after writing every row) when a model stage failed on more than this share of "
        "its queries (default 0.1; 1 never). --strict is about bad input, this about models",
    )
    g["output"].add_argument(
        "--log-samples",
        choices=["off", "on", "full"],
        default="on",
        help="what the models said, per query and model stage, to OUT/samples.jsonl: on (default: "
        "reply, tokens, prompt hash, outcome, waypoints), full (also the prompt text and the VLM "
        "images under OUT/samples/), off (none)",
    )
    g["method"].add_argument(
        "--robustness",
        action="store_true",
        help="synthetic waypoint oracles with growing error (displaced, deadend, shuffled) in the LLM slot",
    )
    p.set_defaults(func=handlers["bench"])

    p = sub.add_parser("report", help="rebuild a benchmark's report from OUT/results.jsonl (also a partial run)")
    p.add_argument("out", help="the --out folder of a bench run")
    p.set_defaults(func=handlers["report"])
    return parser
