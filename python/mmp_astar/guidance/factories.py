"""Stages from spec strings (``--llm`` / ``--vlm``): ``coarse`` / ``clearance``
(offline), ``none``, ``oracle:KIND:RATE`` (LLM slot only),
``replay:PROVIDER:MODEL`` (answers only from the response cache) or
``PROVIDER:MODEL`` (any OpenAI-compatible endpoint), each described by
its ``StageConfig`` (spec, base URL, the key's variable, cache, request
bounds); ``Endpoint`` holds what a config cannot: the run-time objects a
client is wired to (a reply store, a limiter, a dry run's session).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional

from ..errors import InputError
from .llm import ModelLLM, NoLLM
from .stage_config import StageConfig
from .stages import Proposal, Selection  # noqa: F401  (the slots' return types; re-exported)
from .vlm import ModelVLM, NoVLM

if TYPE_CHECKING:
    from .cache import ReplyStore

# ----------------------------------------------------------------- factories


class Endpoint:
    """How a stage's client is wired at run time, beside its ``StageConfig``
    (which says what the stage is and where its endpoint is, as data that
    travels to workers and into run records): the objects no config holds.
    ``cache``: a reply store instead of the config's cache file (a Dask
    task's replies, ``bench.tasks.TaskCache``); ``limiter``: bounds the
    requests in flight; ``session`` and ``keyless``: a dry run's
    ``requests.Session`` (it records each request and sends nothing) and no
    key read; ``settings`` (a ``client.ClientSettings``) replaces the
    config's request settings whole (its backoff and per-try bounds, which
    a config does not name)."""

    def __init__(
        self,
        *,
        settings: Any = None,
        cache: Optional[ReplyStore] = None,
        limiter: Any = None,
        session: Any = None,
        keyless: bool = False,
        **moved: Any,
    ) -> None:
        refuse_stage_settings(moved, "Endpoint")
        self.settings = settings
        self.cache = cache  # read in the stage's cache mode (ReplyStore.in_mode)
        self.limiter = limiter
        self.session = session
        self.keyless = keyless


# A stage's settings given the ways from before StageConfig, and the config field each is now.
STAGE_SETTINGS = {
    "base_url": "base_url",
    "api_key_env": "key_env",
    "cache_path": "cache",
    "cache_mode": "cache_mode",
    "prompt": "prompt",
    "include_size": "include_size",
    "route_table": "route_table",
    "size": "size",
}


def refuse_stage_settings(given: dict, where: str) -> None:
    """A keyword ``where`` no longer takes: one line naming the StageConfig field it went to."""
    for name in given:
        field = STAGE_SETTINGS.get(name)
        if field is None:
            raise TypeError(f"{where}() got an unexpected keyword argument {name!r}")
        raise TypeError(f"{name} is set on the StageConfig (StageConfig(spec, slot, {field}=...)), not on {where}")


def _client(config: StageConfig, endpoint: Endpoint, *, replay: Optional[bool] = None):
    from .cache import ResponseCache
    from .client import ChatClient

    parsed = config.parsed
    replay = parsed.kind == "replay" if replay is None else replay
    settings = endpoint.settings or config.client_settings()
    cache: Optional[ReplyStore] = None
    mode = "replay" if replay else config.cache_mode
    if endpoint.cache is not None:
        cache = endpoint.cache.in_mode(mode)
    elif config.cache and config.cache != "off":
        cache = ResponseCache(config.cache, mode=mode)
    elif replay:
        raise InputError("replay needs a response cache: give --cache PATH")
    if replay:
        # Answers come only from the cache: no key, no network.
        # The base URL is still named: it is part of every cache key, so replay
        # finds the replies recorded from that endpoint and no other.
        base = config.endpoint_url
        if base is None:
            flag = f"--{config.slot}"
            raise InputError(
                f"{flag} {config.text}: provider {parsed.provider!r} has no preset base URL; give the one its "
                f"replies were recorded from ({flag}-base-url URL): cache keys include the endpoint"
            )
        # No model named: ChatClient refuses the empty name, as from_spec does.
        return ChatClient(
            base_url=base,
            model=parsed.model or "",
            provider=parsed.provider or "",
            settings=settings,
            cache=cache,
            session=endpoint.session,
        )
    return ChatClient.from_spec(
        parsed.model_spec,
        base_url=config.base_url,
        api_key_env=config.key_env,
        settings=settings,
        cache=cache,
        limiter=endpoint.limiter,
        session=endpoint.session,
        keyless=endpoint.keyless,
    )


def make_llm_stage(spec: Any = None, endpoint: Optional[Endpoint] = None, *, diagonal: str = "always", **moved: Any):
    """The LLM slot's stage for ``spec`` (a spec text, a ``StageConfig`` or
    None: coarse). ``diagonal``: the search's move rule, which the offline
    guide's routes follow (a route the search cannot walk guides it nowhere).
    The config's ``route_table``: the offline guide builds its all-pairs
    route table per map (off by default: it pays back only after about 1,400
    queries on one map, docs/benchmarks.md)."""
    refuse_stage_settings(moved, "make_llm_stage")
    endpoint = endpoint or Endpoint()
    config = StageConfig.of(spec, "llm")
    kind = config.parsed.kind
    if kind == "coarse":
        from .offline.coarse import CoarseGuide

        return CoarseGuide(diagonal=diagonal, route_table=config.route_table)
    if config.route_table:
        raise InputError(f"--route-table is a setting of the offline guide coarse, not of --llm {config.text}")
    if kind == "none":
        return NoLLM()
    if kind == "oracle":
        from .oracles import OracleLLM

        assert config.parsed.oracle is not None  # parse_stage_spec read its KIND:RATE
        return OracleLLM(*config.parsed.oracle)
    return ModelLLM(
        _client(config, endpoint),
        prompt=config.prompt or "standard",
        include_size=config.include_size,
        name=config.text,
    )


def make_vlm_stage(spec: Any = None, endpoint: Optional[Endpoint] = None, *, diagonal: str = "always", **moved: Any):
    """The VLM slot's stage for ``spec`` (a spec text, a ``StageConfig`` or
    None: clearance); ``diagonal`` as for ``make_llm_stage`` (the offline
    filter's dead-end test floods with the search's moves)."""
    refuse_stage_settings(moved, "make_vlm_stage")
    endpoint = endpoint or Endpoint()
    config = StageConfig.of(spec, "vlm")
    kind = config.parsed.kind
    if kind == "clearance":
        from .offline.clearance import ClearanceFilter

        return ClearanceFilter(diagonal=diagonal)
    if kind == "none":
        return NoVLM()
    return ModelVLM(_client(config, endpoint), size=config.size, name=config.text)


def check_stage_options(*, vlm_size: int = 768, timeout: Optional[float] = None) -> None:
    """Options of the model stages, checked before any model is called (a bad
    one must not cost a paid call first); the messages name the options (``errors.option``)."""
    StageConfig(slot="vlm", size=vlm_size, timeout=timeout)  # the one check of a stage's settings
