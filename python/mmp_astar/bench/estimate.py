"""What a benchmark run would send, worked out without sending it: ``mmp bench
--dry-run`` (docs/design.md section 10.7).

The dataset is loaded and checked as the run loads it (``run.prepare_run``:
the same refusals, the same skipped queries, on ``--resume`` the same
finished queries left out). Then every query's guidance runs on the run's
own stages (``guiding.guide_query``), whose model clients read the response cache read-only and
"send" through a :class:`DryRunSession`, which records the request and
sends nothing: so each prompt counted is the one the run would send, byte
for byte (the LLM prompt of the run's variant; the VLM's text and two
images, rendered from the LLM reply where the cache holds it), and each
cache hit is found by the client's own request key. No key is read, no
file is written, no folder made.

A VLM call whose LLM reply is not known yet (the LLM call would be sent)
is counted as one call the run may make (it makes none when the reply
leaves no waypoint), its text rendered for ``MAX_LLM_WAYPOINTS`` candidates,
the most the LLM stage hands on: the text differs from any other count by
at most two digits; the two images have the map's size whatever the
candidates.

Prompt tokens: by ``tiktoken`` (or the tiktoken-compatible ``bpe_openai``)
when one is installed and knows the model, else by :func:`template_tokens`,
a count measured on our own templates. Completion tokens: at most the
stage's ``max_tokens`` a call, and the mean of an earlier run's calls where
``OUT/samples.jsonl`` has them. Image tokens are counted where the
provider documents its rule for the model (OpenAI's tile rule for gpt-4o:
``gpt4o_image_tokens``); elsewhere they are not, and the cost is then the
text's alone, said so. Offline stages (coarse, clearance, oracles,
none) make no call and cost nothing.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import requests

from ..errors import CacheMiss, InputError, MMPError
from ..guidance.cache import CachedResponse, ReplyStore
from .methods import Methods
from .metrics import MODEL_STAGES, check_prices, cost_usd
from .options import DEFAULT_METHODS, RunOptions, takes_run_options

# Tokens of a prompt without a tokenizer: 1.91 per group of up to three
# digits, 0.65 per other non-space, non-word character, 1.05 per word of
# letters. Fitted (least squares) to o200k_base counts (bpe-openai 0.1.4, the
# GPT-4o tokenizer, tiktoken-compatible) of 176 rendered prompts: the three
# LLM variants on 15 queries each of the complexity, scale and irregular
# sets (per level 3, seed 5), the MovingAI maze scenario, the demo scene and
# examples/rooms.png, and the VLM prompt for 1..64 candidates. Error: -2.7 %
# .. +0.9 % per prompt against o200k_base, -1.1 % .. +0.9 % against
# cl100k_base (GPT-4); fitted on complexity + scale alone it was within
# -1.6 % .. +0.7 % on the others. A plain characters-per-token ratio does
# worse: 2.18 (standard), 2.39 (cot), 2.57 (repe), 4.54 (VLM) characters a
# token, -28 % .. +16 % per prompt (numbers-only occupancy text is denser).
# Tokenizers that split every digit (Qwen's, Gemma's) count more: not measured.
TOKENS_PER_DIGIT_GROUP = 1.91
TOKENS_PER_SYMBOL = 0.65
TOKENS_PER_WORD = 1.05
TEMPLATE_COUNT = "our template count, within about 3 % of o200k_base"
_DIGITS = re.compile(r"\d{1,3}")
_SYMBOLS = re.compile(r"[^\w\s]")
_WORDS = re.compile(r"[A-Za-z]+")


def template_tokens(text: str) -> int:
    """The prompt's tokens by the count measured on our templates (above), rounded up."""
    return math.ceil(
        TOKENS_PER_DIGIT_GROUP * len(_DIGITS.findall(text))
        + TOKENS_PER_SYMBOL * len(_SYMBOLS.findall(text))
        + TOKENS_PER_WORD * len(_WORDS.findall(text))
    )


def tokenizer_for(model: str):
    """(encode function, its name) of an installed tokenizer that knows
    ``model``, else None. Optional: tiktoken, or bpe_openai (the same API,
    with the encodings inside the package, so it works offline)."""
    for module in ("tiktoken", "bpe_openai"):
        try:
            lib = __import__(module)
            enc = lib.encoding_for_model(model)
            enc.encode("probe")  # tiktoken fetches its encoding files on first use: offline, that fails here
        except Exception:  # not installed, an unknown model, no network for the encoding's file
            continue
        return (lambda text, enc=enc: len(enc.encode(text, disallowed_special=()))), f"{module} {enc.name}"
    return None


# ------------------------------------------------------------------ image tokens

# OpenAI's documented rule for an image of the GPT-4o model (Images and vision
# guide, "Calculating costs"), detail "high": the image is scaled to fit in a
# 2048 x 2048 square, then so that its shortest side is 768 px; each 512 px
# square of the result costs 170 tokens, and 85 are added. Our requests give
# no detail, so the model picks ("auto"), and "low" costs the 85 alone: the
# high-detail figure bounds what a call's two images cost. The scaled sides
# are kept exact and their tiles rounded up (an image is never smaller than
# its tiles). Other models' rules (gpt-4o-mini's larger constants, the
# patch-based gpt-4.1 family) are not spelled here: their images are not counted.
IMAGE_TILE = 512
IMAGE_TILE_TOKENS = 170
IMAGE_BASE_TOKENS = 85
IMAGE_FIT = 2048
IMAGE_SHORT_SIDE = 768
IMAGE_RULE = "OpenAI's tile rule for gpt-4o, high detail: 85 + 170 a 512 px tile"
_GPT4O = re.compile(r"(?:gpt-4o|chatgpt-4o-latest|gpt-4o-\d{4}-\d{2}-\d{2})")


def gpt4o_image_tokens(width: int, height: int) -> int:
    """Tokens of one ``width`` x ``height`` image to gpt-4o, detail high (the rule above)."""
    from fractions import Fraction

    if width <= 0 or height <= 0:
        raise InputError(f"an image is at least 1 x 1 px, got {width} x {height}")
    w, h = Fraction(width), Fraction(height)
    fit = min(Fraction(1), Fraction(IMAGE_FIT) / max(w, h))
    w, h = w * fit, h * fit
    short = Fraction(IMAGE_SHORT_SIDE) / min(w, h)
    w, h = w * short, h * short
    tiles = math.ceil(w / IMAGE_TILE) * math.ceil(h / IMAGE_TILE)
    return IMAGE_BASE_TOKENS + IMAGE_TILE_TOKENS * tiles


def image_rule(provider: str, model: str):
    """(rule name, tokens of a (width, height) image) where the provider documents
    how it counts this model's images, else None (their tokens not counted)."""
    if provider == "openai" and _GPT4O.fullmatch(model or ""):
        return IMAGE_RULE, gpt4o_image_tokens
    return None


# ------------------------------------------------------------------ clients that send nothing


class DryRunStop(Exception):
    """A dry run's client reached the point of sending: the query's guidance
    stops there (deliberately not an MMPError, so no failure policy takes it
    for a failed call)."""


class DryRunSession(requests.Session):
    """The session a dry run's client posts through: records the JSON body
    the client would send, sends nothing, and stops the guidance."""

    def __init__(self) -> None:
        super().__init__()
        self.bodies: List[dict] = []

    def post(self, url, data=None, json=None, **kwargs):
        self.bodies.append(json)
        raise DryRunStop()


class DryRunStore:
    """A read-only view of the response cache (or of none) for one stage:
    counts the hits the client finds by its own request keys; stores nothing.
    A ``cache.ReplyStore``; in replay mode a miss raises CacheMiss, as the
    run's replay cache does."""

    def __init__(self, cache: Optional[ReplyStore], mode: str = "rw", counts: Optional[Dict[str, int]] = None):
        self.cache = cache
        self.mode = mode
        self.counts = counts if counts is not None else {"hits": 0, "misses": 0}

    @property
    def path(self) -> Optional[str]:
        return getattr(self.cache, "path", None)

    def in_mode(self, mode: str) -> "DryRunStore":
        return DryRunStore(self.cache, mode, self.counts)

    def get(self, key: str) -> Optional[CachedResponse]:
        hit = None
        if self.cache is not None:
            try:
                hit = self.cache.get(key)
            except CacheMiss:
                hit = None
        if hit is None:
            self.counts["misses"] += 1
            if self.mode == "replay":
                raise CacheMiss(f"request {key[:16]}... is not in the replay cache")
            return None
        self.counts["hits"] += 1
        return hit

    def put(self, key: str, response: Any, *, model: Optional[str] = None) -> None:
        pass


class DryRun:
    """Per model stage a DryRunStore over the cache and a DryRunSession
    (``tasks.build_stages(spec, dry_run=...)``)."""

    def __init__(self, cache: Optional[ReplyStore]):
        self.stores = {s: DryRunStore(cache) for s in MODEL_STAGES}
        self.sessions = {s: DryRunSession() for s in MODEL_STAGES}

    def store(self, stage: str) -> DryRunStore:
        return self.stores[stage]

    def session(self, stage: str) -> DryRunSession:
        return self.sessions[stage]

    def reset(self) -> None:
        for s in MODEL_STAGES:
            self.stores[s].counts.update(hits=0, misses=0)
            self.sessions[s].bodies.clear()


# ------------------------------------------------------------------ the estimate


@dataclass
class StageEstimate:
    """What one model stage of the run would do. Counts are calls (requests);
    ``prompt_*`` count the text of the calls to send (cache hits cost none)."""

    stage: str  # llm | vlm
    spec: str  # the --llm / --vlm value
    offline: bool  # coarse, clearance, oracle, none: no call, no cost
    endpoint: str = ""
    model: str = ""
    provider: str = ""
    replay: bool = False
    calls: int = 0  # calls the run would make (cache hits included)
    cached: int = 0  # of them, answered by the cache
    to_send: int = 0  # of them, sent to the endpoint (and paid)
    uncertain: int = 0  # of to_send: VLM calls after an LLM reply not known yet (the run may skip them)
    not_sent: int = 0  # LLM prompts over MAX_PROMPT_TOKENS: never sent (the run falls back to A*)
    replay_misses: int = 0  # replay stage: queries the cache cannot answer (error rows)
    prompt_chars: int = 0  # text characters of the calls to send
    prompt_tokens: int = 0  # their tokens (``token_source``), images not included
    token_source: str = ""
    images: int = 0  # images in the calls to send (two a VLM call)
    image_sizes: List[Tuple[int, int]] = field(default_factory=list)  # distinct (width, height) px
    image_tokens: int = 0  # the images' tokens by ``image_rule`` (0 and no rule: not counted)
    image_rule: str = ""  # how they were counted; "" when the provider documents no rule
    max_tokens: Optional[int] = None  # completion tokens at most, a call (the client's max_tokens)
    typical_completion: Optional[float] = None  # mean completion tokens a call of an earlier run
    typical_source: str = ""
    price_in: Optional[float] = None  # USD per million tokens
    price_out: Optional[float] = None

    @property
    def completion_tokens_max(self) -> Optional[int]:
        return None if self.max_tokens is None else self.to_send * self.max_tokens

    @property
    def completion_tokens_typical(self) -> Optional[float]:
        return None if self.typical_completion is None else self.to_send * self.typical_completion

    @property
    def text_only(self) -> bool:
        """True when images are sent whose tokens are not counted: the cost is then the text's alone."""
        return bool(self.images) and not self.image_rule

    @property
    def input_tokens(self) -> int:
        """Prompt tokens to send: the text's, and the images' where a rule counts them."""
        return self.prompt_tokens + self.image_tokens

    @property
    def cost_max_usd(self) -> Optional[float]:
        """With max_tokens a call: an upper bound, or the text's alone (``text_only``);
        None without a price or a max_tokens."""
        price = None if self.price_in is None or self.price_out is None else (self.price_in, self.price_out)
        if self.completion_tokens_max is None:
            return None
        return cost_usd(self.input_tokens, self.completion_tokens_max, price)

    @property
    def cost_typical_usd(self) -> Optional[float]:
        price = None if self.price_in is None or self.price_out is None else (self.price_in, self.price_out)
        if self.completion_tokens_typical is None:
            return None
        return cost_usd(self.input_tokens, self.completion_tokens_typical, price)

    def as_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items()}
        out["image_sizes"] = [list(s) for s in self.image_sizes]
        for name in (
            "completion_tokens_max",
            "completion_tokens_typical",
            "cost_max_usd",
            "cost_typical_usd",
            "text_only",
            "input_tokens",
        ):
            out[name] = getattr(self, name)
        return out


@dataclass
class Estimate:
    """What ``evaluate`` with the same arguments would send (``estimate``)."""

    queries: int  # in the dataset (after limit)
    skipped: Dict[str, int]  # queries with an input problem, by reason (error rows, no call)
    done: int  # finished by an earlier session (resume): not run again
    to_run: int  # queries the run would plan
    methods: List[str]
    stages: List[StageEstimate]
    cache: Optional[str]  # the cache file read (None: none exists yet)
    seconds: float = 0.0

    @property
    def to_send(self) -> int:
        return sum(s.to_send for s in self.stages)

    def as_dict(self) -> dict:
        return {
            "queries": self.queries,
            "skipped": dict(self.skipped),
            "done": self.done,
            "to_run": self.to_run,
            "methods": list(self.methods),
            "cache": self.cache,
            "to_send": self.to_send,
            "stages": [s.as_dict() for s in self.stages],
        }


def typical_completion(samples: Sequence[dict], stage: str) -> Tuple[Optional[float], int]:
    """(mean completion tokens, calls) of ``stage``'s sample lines that report them."""
    counts = [
        s["tokens_out"]
        for s in samples
        if s.get("stage") == stage and isinstance(s.get("tokens_out"), int) and s["tokens_out"] > 0
    ]
    return (sum(counts) / len(counts), len(counts)) if counts else (None, 0)


def estimate_items(
    items,
    methods,
    spec,
    *,
    done: Sequence[str] = (),
    cache_path: Optional[str] = None,
    prices: Optional[dict] = None,
    samples: Sequence[dict] = (),
    samples_source: str = "",
    robot=None,
) -> Estimate:
    """The estimate of a run of ``methods`` on ``items`` with the model stages
    of ``spec`` (``tasks.PlannerSpec``; None: no model stage), the queries in
    ``done`` left out. ``cache_path``: an existing response cache, read
    only. ``samples``: an earlier run's sample lines (typical completion).
    ``robot``: the run's (``robot.Robot``): the stages see each map as the
    run's do (``bench.robot``: the VLM's pictures and prompt show its zone)."""
    import time
    from dataclasses import replace
    from functools import partial

    from ..guidance.cache import ResponseCache
    from ..guidance.guiding import count_guides, guide_query
    from ..guidance.llm import MAX_LLM_WAYPOINTS
    from ..guidance.prompts import render_vlm_prompt
    from ..render import robot_zone, vlm_canvas
    from .robot import robot_map
    from .tasks import build_stages

    t0 = time.perf_counter()
    prices = check_prices(prices)
    done_set = set(done)
    todo = [it for it in items if it.qid not in done_set]
    skipped: Dict[str, int] = {}
    for it in todo:
        if it.problem:
            skipped[it.problem[0]] = skipped.get(it.problem[0], 0) + 1
    todo = [it for it in todo if not it.problem]
    names = [m.name for m in methods]
    if spec is None:
        return Estimate(len(items), skipped, len(items) - len(todo) - sum(skipped.values()), len(todo), names, [], None)

    stages: Dict[str, StageEstimate] = {}
    for s in MODEL_STAGES:
        e = _stage(s, getattr(spec, s), prices, samples, samples_source)
        if e is not None:
            stages[s] = e
    cache = None
    if cache_path is not None and os.path.isfile(cache_path):
        cache = ResponseCache(cache_path, mode="replay", snapshot=True)  # read only, nothing made beside it
    try:
        if any(not e.offline for e in stages.values()):
            if cache is None and any(e.replay for e in stages.values()):
                raise InputError("replay needs a response cache: give --cache PATH (an existing one)")
            counters = {}
            for s, e in stages.items():
                e.token_source, counters[s] = _counter(e.model)
            dry = DryRun(cache)
            llm_stage, vlm_stage = build_stages(replace(spec, cluster=False), dry_run=dry)
            guides = count_guides(llm_stage, spec.guide_waypoint_counts).values()
            compat = spec.compat or "off"
            for it in todo:
                # The map as the run's stages see it (a robot's: its zone in the VLM's pictures).
                scene = it.scene if robot is None else robot_map(it.scene, robot).scene
                for guide in guides:  # one guidance per waypoint count, as the run's query
                    dry.reset()
                    guided = partial(guide_query, scene, it.start, it.goal, guide, vlm_stage, compat=compat)
                    _guide_one(guided, dry, stages, counters)
                    llm, vlm = stages.get("llm"), stages.get("vlm")
                    llm_sent = llm is not None and not llm.offline and bool(dry.sessions["llm"].bodies)
                    if llm_sent and vlm is not None and not vlm.offline:
                        # The VLM's call waits on that LLM reply: counted as one the run may make.
                        text = render_vlm_prompt(MAX_LLM_WAYPOINTS, robot_zone=robot_zone(scene) is not None)
                        vlm.calls += 1
                        vlm.to_send += 1
                        vlm.uncertain += 1
                        vlm.prompt_chars += len(text)
                        vlm.prompt_tokens += counters["vlm"](text)
                        canvas = vlm_canvas(scene, size=spec.vlm.size)
                        _add_images(vlm, [canvas, canvas])
        for e in stages.values():
            if e.offline:
                e.calls = 0
    finally:
        if cache is not None:
            cache.close()
    return Estimate(
        len(items),
        skipped,
        len(items) - len(todo) - sum(skipped.values()),
        len(todo),
        names,
        list(stages.values()),
        cache_path if cache is not None else None,
        time.perf_counter() - t0,
    )


def _stage(stage: str, config, prices, samples, samples_source) -> Optional[StageEstimate]:
    """What one stage (a ``StageConfig``; None: the run has no such stage) is, before counting its calls."""
    if config is None:
        return None
    e = StageEstimate(stage, config.text, not config.calls_model)
    if e.offline:
        return e
    from ..guidance.secrets import safe_url

    e.replay = config.parsed.kind == "replay"
    e.endpoint, e.model, e.provider = (
        safe_url(config.endpoint_url or ""),
        config.parsed.model or "",
        config.parsed.provider,
    )
    settings = config.client_settings()
    e.max_tokens = getattr(settings, "max_tokens", None)
    e.typical_completion, n = typical_completion(samples, stage)
    if n:
        e.typical_source = f"mean of {n} calls in {samples_source}"
    if stage in prices:
        e.price_in, e.price_out = prices[stage]
    return e


def _counter(model: str):
    """(its name, a function counting a text's tokens) for ``model``."""
    found = tokenizer_for(model) if model else None
    if found is not None:
        return found[1], found[0]
    return TEMPLATE_COUNT, template_tokens


def _add_images(e: StageEstimate, sizes) -> None:
    """Images of the calls to send: counted, their sizes kept, their tokens by the stage's rule."""
    rule = image_rule(e.provider, e.model)
    for size in sizes:
        size = (int(size[0]), int(size[1]))
        e.images += 1
        if size not in e.image_sizes:
            e.image_sizes.append(size)
        if rule is not None:
            e.image_rule = rule[0]
            e.image_tokens += rule[1](*size)


def _text_of(body: dict) -> Tuple[str, List[str]]:
    """(the text parts joined, the image data URLs) of a chat request body."""
    texts: List[str] = []
    images: List[str] = []
    for message in body.get("messages", []):
        content = message.get("content")
        if isinstance(content, str):
            texts.append(content)
        elif isinstance(content, list):
            for part in content:
                if part.get("type") == "text":
                    texts.append(part.get("text", ""))
                elif part.get("type") == "image_url":
                    images.append(part["image_url"]["url"])
    return "".join(texts), images


def _png_size(data_url: str) -> Tuple[int, int]:
    """(width, height) of a data:image/png;base64 URL, read from its IHDR."""
    import base64

    head = base64.b64decode(data_url.split(",", 1)[1][:64])
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _guide_one(guided: Callable[[], Any], dry: DryRun, stages: Dict[str, StageEstimate], counters: dict) -> None:
    """One query's guidance (``guided()``, on the dry run's clients), added to the stages."""
    res = None
    try:
        res = guided()
    except DryRunStop:
        pass  # the first call to send: what follows waits on its reply
    except CacheMiss:
        for s in MODEL_STAGES:
            e = stages.get(s)
            if e is not None and e.replay and dry.stores[s].counts["misses"]:
                e.replay_misses += 1
                break
    except MMPError:
        pass  # the run makes this query an error row; no call is sent for it
    for s, e in stages.items():
        if e.offline:
            continue
        hits = dry.stores[s].counts["hits"]
        e.calls += hits
        e.cached += hits
        for body in dry.sessions[s].bodies:
            text, images = _text_of(body)
            e.calls += 1
            e.to_send += 1
            e.prompt_chars += len(text)
            e.prompt_tokens += counters[s](text)
            _add_images(e, [_png_size(url) for url in images])
        call = res.calls.get(s) if res is not None else None
        if call is not None and call.get("kind") == "prompt too large":
            e.not_sent += 1


# ------------------------------------------------------------------ the Python API of `mmp bench --dry-run`


@takes_run_options
def estimate(
    dataset, methods: Methods = DEFAULT_METHODS, *, options: Optional[RunOptions] = None, **keywords
) -> Estimate:
    """What ``bench.evaluate(dataset, methods, options=options, **keywords)``
    would send, sending nothing and writing nothing (no key needed): the same
    options (``RunOptions``), checked as the run checks them
    (``run.prepare_run``), so the same input is refused. ``out``: optional;
    the run's refusals of it are made (not a folder, not empty without
    ``resume`` or ``force``, inside the dataset), with ``resume`` its
    finished queries are left out and its settings must match, its
    ``samples.jsonl`` gives the typical completion tokens, and its
    ``responses.sqlite`` is the default cache. ``cache``: the response cache
    whose hits are counted (read only); ``off``: none.
    """
    from .out_dir import check_apart, check_out_dir, existing_cache_path, resuming
    from .resume import check_resume
    from .run import check_strict, prepare_run
    from .samples import SAMPLES_FILE, read_samples

    o = RunOptions.of(options, keywords, "estimate")
    out = o.out
    plan = prepare_run(dataset, methods, o)
    if o.strict:
        check_strict(plan.items)
    folder = None
    done: List[str] = []
    samples: List[dict] = []
    resume = o.resume
    if out is not None:
        check_apart(str(out), str(dataset))
        folder = check_out_dir(str(out), force=o.force, resume=resume)
        resume = resuming(folder, resume)  # an empty or missing folder: the run would start there
    if resume:
        assert folder is not None  # refused above without out
        done = list(check_resume(folder, plan.methods, plan.items, plan.settings, plan.info).done)
    if folder is not None and folder.is_dir():
        samples = read_samples(folder / SAMPLES_FILE)
    cache_path = existing_cache_path(o.cache, folder, plan.spec)
    return estimate_items(
        plan.items,
        plan.methods,
        plan.spec,
        done=done,
        cache_path=cache_path,
        prices=o.stage_prices,
        samples=samples,
        samples_source=str(folder / SAMPLES_FILE) if folder is not None else "",
        robot=plan.robot,
    )
