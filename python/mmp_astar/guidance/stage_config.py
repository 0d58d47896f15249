"""One model stage's configuration, and the one parser of stage specs
(``--llm`` / ``--vlm``; docs/design.md section 8.1).

A spec is ``coarse`` / ``clearance`` (the slots' offline stand-ins), ``none``,
``oracle:KIND:RATE`` (LLM slot only), ``PROVIDER:MODEL`` (any
OpenAI-compatible endpoint; only the first colon separates) or
``replay:PROVIDER:MODEL`` (answers only from the response cache).
:func:`parse_stage_spec` is the only code that splits one; every module asks
it (or a :class:`StageConfig`, which holds its parse) what a spec is.

A :class:`StageConfig` is everything a stage is built from: the spec, the
endpoint's base URL, the *name* of the key's environment variable (never the
key: a config travels to workers and into run records), the response cache,
the request bounds and the slot's own settings. It is checked when made.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import re
from dataclasses import dataclass, field
from typing import Any, Optional, Tuple

from ..errors import InputError, option

SLOTS = ("llm", "vlm")
DEFAULT_SPECS = {"llm": "coarse", "vlm": "clearance"}  # the offline stand-ins (design.md section 8.5)
CACHE_MODES = ("rw", "replay")  # no cache is cache="off"
MODEL_KINDS = ("model", "replay")  # the kinds that call an endpoint (or replay one from the cache)
ORACLE_KINDS = ("exact", "displaced", "deadend", "shuffled")  # oracle:KIND:RATE (guidance.oracles)


@dataclass(frozen=True)
class StageSpec:
    """What a spec says. ``kind``: coarse | clearance | none | oracle | model |
    replay; ``provider`` / ``model`` for the two model kinds (lower-cased
    provider; model None when only a provider was named)."""

    text: str  # the spec as parsed (stripped; the slot's default when none was given)
    kind: str
    provider: Optional[str] = None
    model: Optional[str] = None
    oracle: Optional[Tuple[str, float]] = None  # oracle: its (KIND, RATE)

    @property
    def calls_model(self) -> bool:
        """True when the stage calls an endpoint or replays its answers."""
        return self.kind in MODEL_KINDS

    @property
    def model_spec(self) -> str:
        """``PROVIDER:MODEL`` without ``replay:`` (a model kind only)."""
        return self.text[len("replay:") :] if self.kind == "replay" else self.text


def parse_stage_spec(text: Optional[str], slot: str = "llm") -> StageSpec:
    """The one parser of ``--llm`` / ``--vlm`` specs; None or "" is the slot's
    default. Bad input: one line naming the flag and what it takes."""
    from .presets import parse_model_spec

    if slot not in SLOTS:
        raise InputError(f"stage slot {slot!r} is not one of {', '.join(SLOTS)}")
    if text is not None and not isinstance(text, str):
        raise InputError(f"--{slot} {text!r}: a stage spec is a str, not {type(text).__name__}")
    spec = (text or DEFAULT_SPECS[slot]).strip() or DEFAULT_SPECS[slot]
    if spec == DEFAULT_SPECS[slot] or spec == "none":
        return StageSpec(spec, spec)
    if slot == "llm" and spec.startswith("oracle:"):
        return StageSpec(spec, "oracle", oracle=_oracle(spec))
    replay = spec.startswith("replay:")
    model_spec = spec[len("replay:") :] if replay else spec
    if ":" not in model_spec:
        raise InputError(f"--{slot} {spec!r}: use {DEFAULT_SPECS[slot]}, none, replay:PROVIDER:MODEL or PROVIDER:MODEL")
    try:
        ms = parse_model_spec(model_spec)
    except InputError as exc:
        raise InputError(f"--{slot} {spec!r}: {exc}") from None
    return StageSpec(spec, "replay" if replay else "model", ms.provider, ms.model)


def _oracle(spec: str) -> Tuple[str, float]:
    """``oracle:KIND:RATE``'s KIND and RATE, or one line naming the spec."""
    parts = spec.split(":")
    if len(parts) != 3 or parts[1] not in ORACLE_KINDS:
        raise InputError(f"--llm {spec!r}: use oracle:KIND:RATE with KIND in {', '.join(ORACLE_KINDS)}")
    try:
        rate = float(parts[2])
    except ValueError:
        rate = math.nan
    if not 0.0 <= rate <= 1.0:  # NaN fails this too
        raise InputError(f"--llm {spec!r}: RATE must be a number in [0, 1]")
    return parts[1], rate


def stage_kind(text: Optional[str], slot: str = "llm") -> Optional[str]:
    """The kind of a spec (``StageSpec.kind``), None for one that does not
    parse (the stage's own build says why)."""
    try:
        return parse_stage_spec(text, slot).kind
    except InputError:
        return None


def spec_provider(text: Optional[str], slot: str = "llm") -> Optional[str]:
    """The provider of a model spec (``PROVIDER:MODEL`` / ``replay:PROVIDER:MODEL``),
    None for the other kinds or a spec that does not parse (the stage's own
    build says why)."""
    try:
        parsed = parse_stage_spec(text, slot)
    except InputError:
        return None
    return parsed.provider


# ------------------------------------------------------------------ field checks


def checked(name: str, value: Any, kind: str) -> Any:
    """``value`` of option ``name`` as its kind stores it, or one line naming
    the option (``errors.option``): ``switch`` True/False; ``whole`` any
    integer type, stored as int; ``number`` any real, stored as float;
    ``path`` a str or os.PathLike of str, not empty, no NUL; ``text`` a str.
    (A string where a number goes failed deep inside a run, a truthy "no"
    read as a set switch, a bytes path named a folder ``b'x'``.)"""

    def bad(what: str) -> InputError:
        return InputError(f"{option(name, value)}: {what}, not {type(value).__name__}")

    if kind == "switch":
        if not isinstance(value, bool):
            raise bad("a switch is True or False")
        return value
    if kind == "whole":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise bad("must be a whole number (int)")
        return int(value)
    if kind == "number":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise bad("must be a number")
        return float(value)
    if kind == "path":
        if not isinstance(value, (str, os.PathLike)) or isinstance(os.fspath(value), bytes):
            raise bad("a path is a str or an os.PathLike of str")
        text = os.fspath(value)
        if not text or "\0" in text:
            raise InputError(f"{option(name, value, repr(text))}: a path is not empty and holds no NUL character")
        return value
    if not isinstance(value, str):
        raise bad("must be a str")
    return value


# What each field is (a field whose default is None may be None).
_KINDS = {
    "spec": "text",
    "base_url": "text",
    "key_env": "text",
    "cache": "path",
    "cache_mode": "text",
    "timeout": "number",
    "max_concurrency": "whole",
    "retries": "whole",
    "prompt": "text",
    "include_size": "switch",
    "size": "whole",
    "route_table": "switch",
}
# The settings of one slot's stages only.
LLM_ONLY = ("prompt", "include_size", "route_table")
VLM_ONLY = ("size",)
MAX_RETRIES = 20
_ENV_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")  # a variable the shell can set


@dataclass(frozen=True)
class StageConfig:
    """One model stage (module docstring). ``StageConfig("openai:gpt-4o-mini",
    "vlm", timeout=60)``; ``StageConfig.of(value, slot)`` takes a spec text, a
    config or None (the slot's default). Give the fields after ``slot`` by name."""

    spec: Optional[str] = None  # None: the slot's default (coarse / clearance)
    slot: str = "llm"  # llm | vlm
    base_url: Optional[str] = None  # None: the provider's preset
    key_env: Optional[str] = None  # the variable that holds the key (never the key); set: required
    cache: Optional[str] = None  # response cache file, or "off" (None: none; mmp bench: OUT/responses.sqlite)
    cache_mode: str = "rw"  # rw | replay
    timeout: Optional[float] = None  # seconds for one call, retries included (None: ClientSettings')
    max_concurrency: Optional[int] = None  # calls in flight to the endpoint
    retries: Optional[int] = None  # tries after the first (None: ClientSettings')
    prompt: Optional[str] = None  # LLM: prompt variant (None: standard)
    include_size: bool = False  # LLM: the map's size in the prompt
    size: int = 768  # VLM: the images' canvas side in pixels
    route_table: bool = False  # LLM coarse: its all-pairs route table per map
    parsed: StageSpec = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from .client import MAX_CONCURRENCY
        from .prompts import LLM_VARIANTS

        if self.slot not in SLOTS:
            raise InputError(f"stage slot {self.slot!r} is not one of {', '.join(SLOTS)}")
        for name, kind in _KINDS.items():
            value = getattr(self, name)
            if value is None and getattr(type(self), name, None) is None:
                continue
            if name == "key_env" and not isinstance(value, str):  # not shown: it may be the key
                raise InputError(f"{option(self.keyword(name))}: a variable's name (str), not {type(value).__name__}")
            value = checked(self.keyword(name), value, kind)
            object.__setattr__(self, name, os.fspath(value) if kind == "path" else value)
        if self.key_env is not None and not _ENV_NAME.fullmatch(self.key_env):
            # Not shown: what was given may be the key itself.
            raise InputError(
                f"{option(self.keyword('key_env'))}: the name of the environment variable that holds the key "
                "(letters, digits and _, not starting with a digit), not the key; the value given is not shown"
            )
        if self.cache_mode not in CACHE_MODES:
            raise InputError(f"{option(self.keyword('cache_mode'), self.cache_mode)} is not one of rw, replay")
        if self.prompt is not None and self.prompt not in LLM_VARIANTS:
            raise InputError(f"{option('prompt', self.prompt)} is not one of {', '.join(LLM_VARIANTS)}")
        if not 16 <= self.size <= 4096:
            raise InputError(f"{option('vlm_size', self.size)} must be within 16..4096")
        if self.timeout is not None and not (math.isfinite(self.timeout) and 0 < self.timeout <= 86400):
            raise InputError(
                f"{option('timeout', self.timeout, f'{self.timeout:g}')} must be > 0 and at most 86400 seconds"
            )
        if self.max_concurrency is not None and not 1 <= self.max_concurrency <= MAX_CONCURRENCY:
            raise InputError(f"{option('max_concurrency', self.max_concurrency)} must be within 1..{MAX_CONCURRENCY}")
        if self.retries is not None and not 0 <= self.retries <= MAX_RETRIES:
            raise InputError(f"{option(self.keyword('retries'), self.retries)} must be within 0..{MAX_RETRIES}")
        other = VLM_ONLY if self.slot == "llm" else LLM_ONLY
        for name in other:
            if getattr(self, name) != getattr(type(self), name):
                raise InputError(
                    f"{self.keyword(name)} is a setting of the {'VLM' if self.slot == 'llm' else 'LLM'} stage"
                )
        object.__setattr__(self, "parsed", parse_stage_spec(self.spec, self.slot))

    def keyword(self, name: str) -> str:
        """The keyword (and so the flag) that sets field ``name`` of this slot in
        ``evaluate`` / ``RunOptions``: messages name that."""
        if name in ("base_url", "key_env"):
            return f"{self.slot}_{name}"
        if name == "spec":
            return self.slot
        if name == "size":
            return "vlm_size"
        return name

    @classmethod
    def of(cls, value: Any, slot: str) -> "StageConfig":
        """A config from a spec text, a config (of this slot) or None (the slot's default)."""
        if isinstance(value, cls):
            if value.slot != slot:
                raise InputError(f"{slot}: a StageConfig of the {value.slot} slot")
            return value
        if value is not None and not isinstance(value, str):
            raise InputError(
                f"{option(slot)}: a stage spec (str) or a StageConfig, not {type(value).__name__} "
                "(a stage object guides plan_query and a Planner; a run's workers build theirs from a config)"
            )
        return cls(value, slot)

    def replace(self, **changes: Any) -> "StageConfig":
        return dataclasses.replace(self, **changes)

    @property
    def text(self) -> str:
        """The spec as parsed (the slot's default filled in)."""
        return self.parsed.text

    @property
    def calls_model(self) -> bool:
        return self.parsed.calls_model

    @property
    def endpoint_url(self) -> Optional[str]:
        """The base URL the stage talks to: the config's, else its provider's preset (None: neither)."""
        from .presets import PRESETS

        if not self.calls_model:
            return None
        preset = PRESETS.get(self.parsed.provider or "")
        return self.base_url or (preset.base_url if preset else None)

    def client_settings(self):
        """The request settings: ``timeout`` bounds a whole call (tries and
        waits), ``max_concurrency`` the requests in flight, ``retries`` the
        tries after the first; the rest ``ClientSettings``' defaults."""
        from .client import ClientSettings

        fields: dict = {}
        if self.timeout is not None:
            fields.update(
                max_retry_time_s=self.timeout,
                total_timeout_s=min(300.0, self.timeout),
                read_timeout_s=min(120.0, self.timeout),
                connect_timeout_s=min(10.0, self.timeout),
            )
        if self.max_concurrency:
            fields.update(max_concurrency=self.max_concurrency)
        if self.retries is not None:
            fields.update(max_retries=self.retries)
        return ClientSettings(**fields)

    def merged(self, where: str = "", **given: Any) -> "StageConfig":
        """This config with the fields ``given`` (those not None) set: the
        keywords of ``RunOptions`` / ``evaluate`` that name one stage's field
        (``llm_base_url=``, ``prompt=``). A field this config already sets to
        another value is a conflict, refused in one line (``where`` names the
        other spelling)."""
        changes = {}
        for name, value in given.items():
            if value is None:
                continue
            mine = getattr(self, name)
            if mine != getattr(type(self), name) and mine != value:
                raise InputError(
                    f"{self.keyword(name)} given twice: {mine!r} in the {self.slot} StageConfig, "
                    f"{value!r}{f' in {where}' if where else ''}; give it once"
                )
            changes[name] = value
        return self.replace(**changes) if changes else self
