"""Stages from spec strings (``--llm`` / ``--vlm``): ``coarse`` / ``clearance``
(offline), ``none``, ``oracle:KIND:RATE`` (LLM slot only),
``replay:PROVIDER:MODEL`` (answers only from the response cache) or
``PROVIDER:MODEL`` (any OpenAI-compatible endpoint). ``Endpoint`` says how
to reach it: base URL, the key's variable, the cache, request settings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional

from ..errors import InputError, option
from .llm import ModelLLM, NoLLM
from .stage_config import StageConfig
from .stages import Proposal, Selection  # noqa: F401  (the slots' return types; re-exported)
from .vlm import ModelVLM, NoVLM

if TYPE_CHECKING:
    from .cache import ReplyStore

# ----------------------------------------------------------------- factories


@dataclass
class Endpoint:
    """How a stage reaches its endpoint at run time, beside its ``StageConfig``:
    a reply store instead of the config's cache file (a Dask task's replies,
    ``bench.tasks.TaskCache``), a limiter, a dry run's session. ``base_url``,
    ``api_key_env``, ``cache_path``, ``cache_mode`` are the config's fields
    in their form before StageConfig (a value the config sets otherwise is
    refused); ``settings`` (a ``client.ClientSettings``) replaces the
    config's request settings whole."""

    base_url: Optional[str] = None
    api_key_env: Optional[str] = None
    cache_path: Optional[str] = None  # None or "off": no cache
    cache_mode: Optional[str] = None  # None: the config's (rw)
    settings: Any = None  # client.ClientSettings
    # Instead of opening the cache file: a store seen in the stage's cache mode.
    cache: Optional[ReplyStore] = None
    limiter: Any = None  # bounds requests in flight (see ChatClient)
    # A dry run (bench.estimate): the requests.Session the client "sends"
    # through (it records each request and sends nothing), and no key is read.
    session: Any = None
    keyless: bool = False


def stage_config(spec: Any, slot: str, endpoint: Optional[Endpoint] = None, **given: Any) -> StageConfig:
    """The config of a stage given as a spec text, a StageConfig or None,
    with the settings given the older ways (an Endpoint's fields, keywords) folded in."""
    config = StageConfig.of(spec, slot)
    if endpoint is not None:
        config = config.merged(
            "the Endpoint",
            base_url=endpoint.base_url,
            key_env=endpoint.api_key_env,
            cache=endpoint.cache_path,
            cache_mode=endpoint.cache_mode,
        )
    return config.merged("the keywords", **given)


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


def make_llm_stage(
    spec: Any = None,
    endpoint: Optional[Endpoint] = None,
    *,
    prompt: Optional[str] = None,
    include_size: Optional[bool] = None,
    diagonal: str = "always",
    route_table: Optional[bool] = None,
):
    """The LLM slot's stage for ``spec`` (a spec text, a ``StageConfig`` or
    None: coarse). ``diagonal``: the search's move rule, which the offline
    guide's routes follow (a route the search cannot walk guides it nowhere).
    ``prompt``, ``include_size``, ``route_table``: the config's fields, given
    the older way. ``route_table``: the offline guide builds its all-pairs
    route table per map (off by default: it pays back only after about 1,400
    queries on one map, docs/benchmarks.md)."""
    endpoint = endpoint or Endpoint()
    config = stage_config(spec, "llm", endpoint, prompt=prompt, include_size=include_size, route_table=route_table)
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


def make_vlm_stage(
    spec: Any = None, endpoint: Optional[Endpoint] = None, *, size: Optional[int] = None, diagonal: str = "always"
):
    """The VLM slot's stage for ``spec`` (a spec text, a ``StageConfig`` or
    None: clearance); ``diagonal`` as for ``make_llm_stage`` (the offline
    filter's dead-end test floods with the search's moves); ``size``: the
    config's, given the older way."""
    endpoint = endpoint or Endpoint()
    config = stage_config(spec, "vlm", endpoint, size=size)
    kind = config.parsed.kind
    if kind == "clearance":
        from .offline.clearance import ClearanceFilter

        return ClearanceFilter(diagonal=diagonal)
    if kind == "none":
        return NoVLM()
    return ModelVLM(_client(config, endpoint), size=config.size, name=config.text)


def check_stage_options(*, vlm_size: int = 768, timeout: Optional[float] = None, alpha: Optional[float] = None) -> None:
    """Options of the model stages, checked before any model is called (a bad
    one must not cost a paid call first); the messages name the options (``errors.option``)."""
    StageConfig(slot="vlm", size=vlm_size, timeout=timeout)  # the one check of a stage's settings
    if alpha is not None and not 0 < alpha <= 1:  # NaN fails this too
        raise InputError(f"{option('alpha', alpha, f'{alpha:g}')} must be within (0, 1]")
