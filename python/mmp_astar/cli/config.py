"""Settings of the ``mmp`` command: flags win over environment variables,
which win over the TOML file, which wins over the built-in defaults.

The file (``--config PATH``, else ``$MMP_CONFIG``, else
``~/.config/mmp/config.toml`` when it exists)::

    [defaults]
    llm = "ollama:qwen2.5:7b"      # any --llm value
    vlm = "clearance"
    alpha = 0.7
    prompt = "cot"
    cache = "~/.cache/mmp/responses.sqlite"

    [providers.lab]                 # --llm lab:MODEL
    base_url = "http://127.0.0.1:9000/v1"
    api_key_env = "LAB_API_KEY"     # the variable's name; keys never go in files
    price_in = 0.15                 # USD per million prompt tokens (optional: the cost in
    price_out = 0.60                # mmp bench's report and --dry-run; no built-in prices)

    [providers.openai]              # a preset provider: prices only (or its api_key_env)
    price_in = 2.5
    price_out = 10

Environment variables: MMP_LLM, MMP_VLM, MMP_ALPHA, MMP_PROMPT, MMP_CACHE.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Dict, Optional, Tuple, Union

from ..bench.metrics import check_price
from ..errors import InputError
from ..guidance.stage_config import StageConfig

# setting -> (environment variable, type, built-in default)
SETTINGS: Dict[str, Tuple[str, type, Any]] = {
    "llm": ("MMP_LLM", str, "coarse"),
    "vlm": ("MMP_VLM", str, "clearance"),
    "alpha": ("MMP_ALPHA", float, None),
    "prompt": ("MMP_PROMPT", str, "standard"),
    "cache": ("MMP_CACHE", str, None),
}
PROMPTS = ("standard", "cot", "repe")
PROVIDER_KEYS = {"base_url", "api_key_env", "price_in", "price_out"}
PRICE_KEYS = ("price_in", "price_out")


def default_path() -> Optional[Path]:
    env = os.environ.get("MMP_CONFIG")
    if env:
        return Path(env)
    home = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "mmp" / "config.toml"
    return home if home.exists() else None


def _toml_loads(text: str, path: Path) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - older Pythons
        try:
            import tomli as tomllib
        except ImportError:
            raise InputError(f"{path}: reading a TOML config needs Python 3.11+ or `pip install tomli`") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: invalid TOML ({exc})") from None


def load(path: Optional[os.PathLike]) -> dict:
    """The validated config file as {"defaults": {...}, "providers": {name: {...}}} ({} without a file)."""
    if path is None:
        return {"defaults": {}, "providers": {}}
    try:
        path = Path(path).expanduser()
    except RuntimeError:  # "~nosuchuser/...": no such home folder
        raise InputError(f"config path {str(path)!r}: cannot expand '~' (no such user or no home folder)") from None
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: config file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read config ({exc.__class__.__name__})") from None
    doc = _toml_loads(text, path)
    unknown = set(doc) - {"defaults", "providers"}
    if unknown:
        raise InputError(f"{path}: unknown section(s) {', '.join(sorted(unknown))} (expected defaults, providers)")
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError(f"{path}: [defaults] must be a table")
    for key, value in defaults.items():
        if key not in SETTINGS:
            raise InputError(f"{path}: unknown setting defaults.{key} (known: {', '.join(SETTINGS)})")
        _convert(value, key, f"{path}: defaults.{key}")
    from ..guidance.client import PRESETS

    providers = doc.get("providers", {})
    if not isinstance(providers, dict):
        raise InputError(f"{path}: [providers] must hold tables like [providers.NAME]")
    for name, table in providers.items():
        if not isinstance(table, dict):
            raise InputError(f"{path}: providers.{name} must be a table")
        if "api_key" in table or "key" in table:
            raise InputError(
                f"{path}: providers.{name}: API keys never go in files; name the environment variable with api_key_env"
            )
        extra = set(table) - PROVIDER_KEYS
        # A preset provider (its URL built in) or a table of prices alone needs no base_url.
        endpoint_needed = name not in PRESETS and "api_key_env" in table
        if extra or ("base_url" not in table and (endpoint_needed or not table)):
            raise InputError(
                f"{path}: providers.{name} needs base_url (and optionally api_key_env, price_in, price_out), "
                f"got {', '.join(sorted(table)) or 'nothing'}"
            )
        for k, v in table.items():
            if k in PRICE_KEYS:
                check_price(v, f"{path}: providers.{name}.{k}")
            elif not isinstance(v, str) or not v:
                raise InputError(f"{path}: providers.{name}.{k} must be a non-empty string")
        if ("price_in" in table) != ("price_out" in table):
            raise InputError(f"{path}: providers.{name}: price_in and price_out go together")
    return {"defaults": dict(defaults), "providers": {k: dict(v) for k, v in providers.items()}}


def _convert(value: Any, name: str, where: str) -> Any:
    _, typ, _ = SETTINGS[name]
    out: Union[float, str]
    try:
        if typ is float:
            if isinstance(value, bool):
                raise ValueError
            out = float(value)
        else:
            if not isinstance(value, str):
                raise ValueError
            out = value
    except (TypeError, ValueError):
        raise InputError(f"{where} must be a {typ.__name__}, got {value!r}") from None
    if name == "prompt" and out not in PROMPTS:
        raise InputError(f"{where} must be one of {', '.join(PROMPTS)}, got {out!r}")
    return out


def resolve(args, config: dict) -> None:
    """Fill every setting the flags left unset (None) from env, file, default."""
    for name, (env, _, default) in SETTINGS.items():
        if not hasattr(args, name) or getattr(args, name) is not None:
            continue
        if os.environ.get(env):
            value = _convert(os.environ[env], name, f"environment variable {env}")
        elif name in config["defaults"]:
            value = config["defaults"][name]
            value = _convert(value, name, f"config defaults.{name}")
            if name == "cache" and value != "off":
                try:
                    value = str(Path(value).expanduser())
                except RuntimeError:
                    raise InputError(
                        f"config defaults.cache {value!r}: cannot expand '~' (no such user or no home folder)"
                    ) from None
        else:
            value = default
        setattr(args, name, value)


def _provider_table(config: dict, spec: Optional[str], slot: str = "llm") -> Optional[dict]:
    """The config file's table of the provider of ``PROVIDER:MODEL`` / ``replay:PROVIDER:MODEL``."""
    from ..guidance.stage_config import spec_provider

    provider = spec_provider(spec, slot)  # lower-cased, as the client names it
    tables = config.get("providers", {})
    if not provider:
        return None
    return tables.get(provider) or next((t for name, t in tables.items() if name.lower() == provider), None)


def provider_endpoint(config: dict, spec: Optional[str]) -> Tuple[Optional[str], Optional[str]]:
    """(base_url, api_key_env) of a provider defined in the config file, for
    a spec ``PROVIDER:MODEL`` or ``replay:PROVIDER:MODEL``; (None, None) otherwise."""
    table = _provider_table(config, spec)
    if not table:
        return None, None
    return table.get("base_url"), table.get("api_key_env")


def provider_price(config: dict, spec: Optional[str]) -> Optional[Tuple[float, float]]:
    """(price_in, price_out), USD per million tokens, of the provider of
    ``PROVIDER:MODEL`` / ``replay:PROVIDER:MODEL`` in the config file; None
    when the file sets none."""
    table = _provider_table(config, spec) or {}
    if "price_in" not in table:
        return None
    return float(table["price_in"]), float(table["price_out"])


def stage_configs(args) -> Tuple[StageConfig, StageConfig]:
    """The flags of the two model stages (``--llm``, ``--llm-base-url``,
    ``--api-key-env``, ``--cache``, ``--timeout``, ...) as their
    ``StageConfig``s, the config file's provider filling in the base URL and
    the key's variable; what ``mmp plan`` and ``mmp bench`` build their stages from."""
    configs = []
    for slot in ("llm", "vlm"):
        spec = getattr(args, slot)
        base_url, key_env = provider_endpoint(args.config_table, spec)
        fields: Dict[str, Any] = dict(
            base_url=getattr(args, f"{slot}_base_url") or base_url,
            key_env=args.api_key_env or key_env,
            cache=getattr(args, "cache", None),
            cache_mode=getattr(args, "cache_mode", None) or "rw",
            timeout=getattr(args, "timeout", None),
            max_concurrency=getattr(args, "max_concurrency", None),
        )
        if slot == "llm":
            fields.update(prompt=args.prompt, include_size=args.include_size, route_table=args.route_table)
        else:
            fields.update(size=args.vlm_size)
        configs.append(StageConfig(spec, slot, **fields))
    return configs[0], configs[1]
