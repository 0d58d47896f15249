"""What a benchmark run is given besides its dataset and methods: ``mmp
bench``'s flags as one frozen value (docs/design.md sections 9 and 13).

``run.evaluate``, ``run.prepare_run`` and ``estimate.estimate`` take one
:class:`RunOptions`; ``cli.bench.run_options`` builds it from the flags, and
``evaluate(dataset, methods, llm=..., out=...)`` builds it from the keywords.
A field has the name of its flag (``--max-failed-calls``: ``max_failed_calls``),
except ``llm_key_env`` / ``vlm_key_env`` (``--api-key-env`` or the config
file's provider, per stage), ``prices`` (``--llm-price`` / ``--vlm-price``)
and ``command`` (the command line report.md shows).

Its values are checked when it is made (each field's type, then its value):
one place refuses a bad option, before a dataset is read or a file written.
What depends on more than the options is checked where it is known:
``$MMP_DASK_SCHEDULER`` and ``$MMP_DASK_CONNECT_TIMEOUT``, the methods, and
what a stage spec allows (``run.prepare_run``). The messages name the
keywords (``force=True``), or the flags while the CLI runs (``errors.option``).
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any, Callable, Dict, Mapping, Optional, Tuple, TypeVar

from ..errors import InputError, option

DEFAULT_METHODS = "astar,llm-astar,mmp-astar"
EXECUTORS = ("threads", "dask")
# The fields of each kind (the rest: llm, vlm, scheduler, the URLs, the key
# variables and command are text; out and cache paths; prices a dict). A field
# whose default is None may be None.
SWITCHES = ("resume", "force", "strict", "alpha_sweep", "pareto", "include_size", "route_table")
WHOLE_NUMBERS = ("workers", "limit", "vlm_size", "max_concurrency")
NUMBERS = ("alpha", "timeout", "max_failed_calls")
PATHS = ("out", "cache")


@dataclass(frozen=True)
class RunOptions:
    """A benchmark run's options, checked (module docstring). Give the
    fields by name: their order is not part of the API."""

    llm: Optional[str] = None  # the LLM stage spec (None: coarse)
    vlm: Optional[str] = None  # the VLM stage spec (None: clearance)
    out: Any = None  # the run folder (str or Path); None: nothing written
    executor: str = "threads"  # threads | dask
    workers: int = 1
    scheduler: Optional[str] = None  # tcp:// or tls:// address of a running Dask scheduler
    resume: bool = False
    force: bool = False
    strict: bool = False
    limit: Optional[int] = None  # only the first N queries
    alpha: Optional[float] = None  # of the mmp-astar names that name none (None: DEFAULT_ALPHA)
    alpha_sweep: bool = False
    decay: Optional[str] = None  # of the mmp-astar names that name none (None: DEFAULT_DECAY)
    pareto: bool = False
    prompt: Optional[str] = None  # LLM prompt variant (None: standard)
    include_size: bool = False
    llm_base_url: Optional[str] = None
    vlm_base_url: Optional[str] = None
    llm_key_env: Optional[str] = None  # the environment variable that holds the key (never the key)
    vlm_key_env: Optional[str] = None
    cache: Optional[str] = None  # response cache file, "off"; None: OUT/responses.sqlite when a stage calls a model
    cache_mode: str = "rw"  # rw | replay
    vlm_size: int = 768
    timeout: Optional[float] = None  # seconds for one model call, retries included
    max_concurrency: Optional[int] = None  # model calls in flight per endpoint
    heuristic: str = "auto"  # resolved per the dataset's rule and the mode (options.resolve_heuristic)
    diagonal: Optional[str] = None  # None: the dataset's convention (datasets.dataset_diagonal)
    compat: str = "off"
    mode: str = "reference"  # the search mode (reference: the paper's counts; fast)
    max_failed_calls: float = 0.1
    log_samples: str = "on"  # off | on | full
    route_table: bool = False
    prices: Optional[dict] = None  # {stage: (price_in, price_out)} USD per million tokens
    command: str = "mmp_astar.bench.evaluate(...)"

    def __post_init__(self) -> None:
        """The one check of the options: every field's type (``check_types``),
        then its value (the order of today's messages: the prices, the model
        stages', the run's)."""
        from ..guidance.client import MAX_CONCURRENCY
        from ..guidance.factories import check_stage_options
        from .cluster import check_scheduler_address
        from .executors import check_workers
        from .metrics import check_prices

        check_types(self)
        object.__setattr__(self, "prices", check_prices(self.prices))  # {stage: (float, float)}
        check_stage_options(vlm_size=self.vlm_size, timeout=self.timeout, alpha=self.alpha)
        check_workers(self.workers)
        if not 0 <= self.max_failed_calls <= 1:  # NaN fails this too
            raise InputError(
                f"{option('max_failed_calls', self.max_failed_calls, f'{self.max_failed_calls:g}')} must be within 0..1"
            )
        if self.max_concurrency is not None and not 1 <= self.max_concurrency <= MAX_CONCURRENCY:
            raise InputError(f"{option('max_concurrency', self.max_concurrency)} must be within 1..{MAX_CONCURRENCY}")
        if self.limit is not None and self.limit < 1:
            raise InputError(f"{option('limit', self.limit)} must be >= 1")
        if self.resume and self.out is None:
            raise InputError(f"{option('resume', True)} needs {option('out')}, the folder of the run to continue")
        if self.scheduler and self.executor != "dask":
            raise InputError(f"{option('scheduler')} needs {option('executor', 'dask')}")
        if self.scheduler:
            check_scheduler_address(self.scheduler, option("scheduler"))

    @property
    def stage_prices(self) -> Dict[str, Tuple[float, float]]:
        """The prices as ``metrics.check_prices`` gives them ({} when none is known)."""
        return dict(self.prices or {})

    @classmethod
    def names(cls) -> Tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def of(cls, options: Optional["RunOptions"], keywords: Mapping[str, Any], caller: str) -> "RunOptions":
        """``options`` (default: the defaults) with the fields ``keywords``
        names replaced: what ``caller(dataset, methods, options=..., **keywords)``
        runs with. A keyword that names no field is a TypeError, as Python's own."""
        unknown = [k for k in keywords if k not in cls.names()]
        if unknown:
            raise TypeError(f"{caller}() got an unexpected keyword argument {unknown[0]!r}")
        if options is None:
            return cls(**keywords)
        if not isinstance(options, cls):
            raise TypeError(f"{caller}() options must be a RunOptions, not {type(options).__name__}")
        return dataclasses.replace(options, **keywords) if keywords else options


F = TypeVar("F", bound=Callable[..., Any])


def takes_run_options(fn: F) -> F:
    """Give ``fn(dataset, methods=DEFAULT_METHODS, *, options=None, **keywords)``
    the signature that spells out the keywords (RunOptions' fields, with
    their defaults), so ``help()`` and ``inspect.signature`` show them."""
    sig = inspect.signature(fn)
    head = [p for p in sig.parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    fields = [
        inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default, annotation=f.type)
        for f in dataclasses.fields(RunOptions)
    ]
    fn.__signature__ = sig.replace(parameters=head + fields)  # type: ignore[attr-defined]
    return fn


def choices() -> Dict[str, Tuple[str, ...]]:
    """The fields that take one of a few words, and those words."""
    from ..guidance.cache import CACHE_MODES
    from ..guidance.prompts import LLM_VARIANTS
    from ..options import MODES
    from ..search import COMPAT_MODES, DECAYS, DIAGONALS, HEURISTICS
    from .samples import LOG_SAMPLES

    return {
        "executor": EXECUTORS,
        "mode": MODES,
        "cache_mode": tuple(m for m in CACHE_MODES if m != "off"),  # no cache is cache="off"
        "heuristic": HEURISTICS,
        "diagonal": DIAGONALS,
        "compat": COMPAT_MODES,
        "decay": DECAYS,
        "prompt": tuple(LLM_VARIANTS),
        "log_samples": LOG_SAMPLES,
    }


def check_types(o: RunOptions) -> None:
    """Each field of ``o`` of its kind, refused in one line naming it (a
    string where a number goes failed deep inside the run, a truthy "no" read
    as a set switch, a bytes path named a folder ``b'x'``); whole numbers and
    numbers of any numeric type are stored as int and float, paths as str."""
    import numbers
    import os

    words = choices()
    for f in dataclasses.fields(o):
        name, value = f.name, getattr(o, f.name)
        if value is None and f.default is None:
            continue

        def bad(what: str) -> InputError:
            return InputError(f"{option(name, value)}: {what}, not {type(value).__name__}")

        if name in SWITCHES:
            if not isinstance(value, bool):
                raise bad("a switch is True or False")
        elif name in WHOLE_NUMBERS:
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise bad("must be a whole number (int)")
            object.__setattr__(o, name, int(value))
        elif name in NUMBERS:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise bad("must be a number")
            object.__setattr__(o, name, float(value))
        elif name in PATHS:
            if not isinstance(value, (str, os.PathLike)) or isinstance(os.fspath(value), bytes):
                raise bad("a path is a str or an os.PathLike of str")
            text = os.fspath(value)
            if not text or "\0" in text:
                raise InputError(f"{option(name, value, repr(text))}: a path is not empty and holds no NUL character")
            object.__setattr__(o, name, text if name == "cache" else value)
        elif name == "prices":
            if not isinstance(value, dict):
                raise bad('a dict {"llm": (price_in, price_out), ...}')
        elif not isinstance(value, str):
            raise bad("must be a str")
        elif name in words and value not in words[name]:
            raise InputError(f"{option(name, value)} is not one of {', '.join(words[name])}")
