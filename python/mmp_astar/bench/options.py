"""What a benchmark run is given besides its dataset and methods: ``mmp
bench``'s flags as one frozen value (docs/design.md sections 9 and 13).

``run.evaluate``, ``run.prepare_run`` and ``estimate.estimate`` take one
:class:`RunOptions`; ``cli.bench.run_inputs`` builds it from the flags, and
``evaluate(dataset, methods, llm=..., out=...)`` builds it from the keywords.
A field has the name of its flag (``--max-failed-calls``: ``max_failed_calls``),
except ``llm_key_env`` / ``vlm_key_env`` (``--api-key-env`` or the config
file's provider, per stage), ``prices`` (``--llm-price`` / ``--vlm-price``)
and ``command`` (the command line report.md shows). ``--alpha`` and
``--decay`` are no field: they fill in the method names that name none
(``methods.MethodNames``), so each ``Method`` carries its own.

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
from ..guidance.stage_config import StageConfig, checked
from ..robot import FIELDS as ROBOT_FIELDS
from ..robot import Robot, check_robot
from .metrics import check_prices

DEFAULT_METHODS = "astar,llm-astar,mmp-astar"
EXECUTORS = ("threads", "dask")
# The fields of each kind (the rest: scheduler and command are text; out a
# path; prices a dict; llm and vlm StageConfigs). A field whose default is
# None may be None.
SWITCHES = ("resume", "force", "strict", "alpha_sweep", "pareto")
WHOLE_NUMBERS = ("workers", "limit")
NUMBERS = ("max_failed_calls", *ROBOT_FIELDS)
PATHS = ("out",)
# The model stages' settings by their keywords before StageConfig (and the
# flags' names): each is the field of one stage's config, or of both.
STAGE_KEYWORDS: Dict[str, Tuple[Tuple[str, str], ...]] = {
    "prompt": (("llm", "prompt"),),
    "include_size": (("llm", "include_size"),),
    "route_table": (("llm", "route_table"),),
    "llm_base_url": (("llm", "base_url"),),
    "llm_key_env": (("llm", "key_env"),),
    "vlm_base_url": (("vlm", "base_url"),),
    "vlm_key_env": (("vlm", "key_env"),),
    "vlm_size": (("vlm", "size"),),
    "cache": (("llm", "cache"), ("vlm", "cache")),
    "cache_mode": (("llm", "cache_mode"), ("vlm", "cache_mode")),
    "timeout": (("llm", "timeout"), ("vlm", "timeout")),
    "max_concurrency": (("llm", "max_concurrency"), ("vlm", "max_concurrency")),
}


@dataclass(frozen=True, init=False)
class RunOptions:
    """A benchmark run's options, checked (module docstring). Give the
    fields by name: their order is not part of the API. ``llm`` / ``vlm``
    are the stages' ``StageConfig``s (a spec text or None is made one); the
    keywords of ``STAGE_KEYWORDS`` (``llm_base_url=``, ``timeout=``, ...)
    set their fields, and one that a config given beside it sets otherwise
    is refused; they read back as properties."""

    llm: StageConfig = None  # type: ignore[assignment]  # the LLM stage (None, a spec text: made one)
    vlm: StageConfig = None  # type: ignore[assignment]  # the VLM stage (spec None: clearance)
    out: Any = None  # the run folder (str or Path); None: nothing written
    executor: str = "threads"  # threads | dask
    workers: int = 1
    scheduler: Optional[str] = None  # tcp:// or tls:// address of a running Dask scheduler
    resume: bool = False
    force: bool = False
    strict: bool = False
    limit: Optional[int] = None  # only the first N queries
    alpha_sweep: bool = False  # every mmp-astar name that names no alpha, at each of methods.ALPHA_SWEEP
    pareto: bool = False
    heuristic: str = "auto"  # resolved per the dataset's rule and the mode (options.resolve_heuristic)
    diagonal: Optional[str] = None  # None: the dataset's convention (datasets.dataset_diagonal)
    compat: str = "off"
    mode: str = "reference"  # the search mode (reference: the paper's counts; fast)
    max_failed_calls: float = 0.1
    log_samples: str = "on"  # off | on | full
    prices: Optional[dict] = None  # {stage: (price_in, price_out)} USD per million tokens
    command: str = "mmp_astar.bench.evaluate(...)"
    # The robot's size (robot.check_robot; None: every move costs its length):
    # every map inflated as Nav2 does, the others Nav2's defaults when None.
    robot_radius: Optional[float] = None
    inflation_radius: Optional[float] = None
    cost_scaling_factor: Optional[float] = None
    cost_travel_multiplier: Optional[float] = None

    def __init__(self, **keywords: Any) -> None:
        refuse_method_settings(keywords)
        fields = {f.name: f for f in dataclasses.fields(self)}
        unknown = [k for k in keywords if k not in fields and k not in STAGE_KEYWORDS]
        if unknown:
            raise TypeError(f"RunOptions() got an unexpected keyword argument {unknown[0]!r}")
        for name, f in fields.items():
            object.__setattr__(self, name, keywords.get(name, f.default))
        # The prices first, then the stages' settings, then the run's (the order of the messages).
        object.__setattr__(self, "prices", check_prices(self.prices) if isinstance(self.prices, dict) else self.prices)
        stages = {slot: StageConfig.of(getattr(self, slot), slot) for slot in ("llm", "vlm")}
        for keyword, targets in STAGE_KEYWORDS.items():
            if keyword in keywords:
                for slot, name in targets:
                    value = keywords[keyword]
                    if value is None:  # None sets nothing, but where the field has no None: its check refuses it
                        if getattr(StageConfig, name) is not None:
                            stages[slot].replace(**{name: None})
                        continue
                    stages[slot] = stages[slot].merged(f"{keyword}=", **{name: value})
        for slot, config in stages.items():
            object.__setattr__(self, slot, config)
        self.__post_init__()

    def __post_init__(self) -> None:
        """The one check of the run's own options: every field's type
        (``check_types``), then its value; the stages' are their StageConfigs'."""
        from .cluster import check_scheduler_address
        from .executors import check_workers

        check_types(self)
        for name in ("cache", "cache_mode"):  # one response cache serves both stages
            mine, other = getattr(self.llm, name), getattr(self.vlm, name)
            if mine != other:
                raise InputError(f"{name}: the llm and vlm StageConfigs share the run's cache: {mine!r} and {other!r}")
        check_workers(self.workers)
        if not 0 <= self.max_failed_calls <= 1:  # NaN fails this too
            raise InputError(
                f"{option('max_failed_calls', self.max_failed_calls, f'{self.max_failed_calls:g}')} must be within 0..1"
            )
        if self.limit is not None and self.limit < 1:
            raise InputError(f"{option('limit', self.limit)} must be >= 1")
        if self.resume and self.out is None:
            raise InputError(f"{option('resume', True)} needs {option('out')}, the folder of the run to continue")
        if self.scheduler and self.executor != "dask":
            raise InputError(f"{option('scheduler')} needs {option('executor', 'dask')}")
        if self.scheduler:
            check_scheduler_address(self.scheduler, option("scheduler"))
        robot_of(self)  # the robot's options, checked as mmp plan checks its flags

    @property
    def robot(self) -> Optional[Robot]:
        """The robot the four options describe (None without ``robot_radius``)."""
        return robot_of(self)

    # The stages' settings under their keywords before StageConfig (run.json's settings keep these names).
    prompt = property(lambda self: self.llm.prompt)
    include_size = property(lambda self: self.llm.include_size)
    route_table = property(lambda self: self.llm.route_table)
    llm_base_url = property(lambda self: self.llm.base_url)
    llm_key_env = property(lambda self: self.llm.key_env)
    vlm_base_url = property(lambda self: self.vlm.base_url)
    vlm_key_env = property(lambda self: self.vlm.key_env)
    vlm_size = property(lambda self: self.vlm.size)
    cache = property(lambda self: self.llm.cache)  # the run's one cache (both stages')
    cache_mode = property(lambda self: self.llm.cache_mode)

    @property
    def stage_prices(self) -> Dict[str, Tuple[float, float]]:
        """The prices as ``metrics.check_prices`` gives them ({} when none is known)."""
        return dict(self.prices or {})

    @classmethod
    def names(cls) -> Tuple[str, ...]:
        """Every keyword ``RunOptions``, ``evaluate`` and ``estimate`` take."""
        return tuple(f.name for f in dataclasses.fields(cls)) + tuple(STAGE_KEYWORDS)

    @classmethod
    def of(cls, options: Optional["RunOptions"], keywords: Mapping[str, Any], caller: str) -> "RunOptions":
        """``options`` (default: the defaults) with the fields ``keywords``
        names replaced: what ``caller(dataset, methods, options=..., **keywords)``
        runs with (a stage keyword replaces that field of ``options``' config).
        A keyword that names no field is a TypeError, as Python's own."""
        refuse_method_settings(keywords, caller)
        unknown = [k for k in keywords if k not in cls.names()]
        if unknown:
            raise TypeError(f"{caller}() got an unexpected keyword argument {unknown[0]!r}")
        if options is None:
            return cls(**keywords)
        if not isinstance(options, cls):
            raise TypeError(f"{caller}() options must be a RunOptions, not {type(options).__name__}")
        if not keywords:
            return options
        given = {f.name: getattr(options, f.name) for f in dataclasses.fields(cls)}
        given.update({k: v for k, v in keywords.items() if k not in STAGE_KEYWORDS})
        stage_keywords = {k: v for k, v in keywords.items() if k in STAGE_KEYWORDS}
        for slot in ("llm", "vlm"):
            config = StageConfig.of(given[slot], slot)
            for keyword, value in stage_keywords.items():  # they replace the fields of options' configs
                changes = {name: value for s, name in STAGE_KEYWORDS[keyword] if s == slot}
                config = config.replace(**changes) if changes else config
            given[slot] = config
        return cls(**given)


def robot_of(o: RunOptions) -> Optional[Robot]:
    """The robot of ``o``'s four robot options, checked (``robot.check_robot``)."""
    return check_robot({name: getattr(o, name) for name in ROBOT_FIELDS}, compat=o.compat)


def refuse_method_settings(keywords: Mapping[str, Any], caller: str = "RunOptions") -> None:
    """alpha and decay are each method's (``Method``; the names' defaults:
    ``methods.MethodNames``), not the run's: one line saying where they went."""
    for name, named in (("alpha", "mmp-astar@A"), ("decay", "mmp-astar/D")):
        if name in keywords:
            where = "RunOptions" if caller == "RunOptions" else f"{caller}()"
            raise TypeError(
                f"{name} is set on the methods, not on {where}: name it ({named}), give a Method({name}=...) "
                f"or MethodNames(text, {name}=...)"
            )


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
    ] + [
        inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY, default=getattr(StageConfig, targets[0][1]))
        for k, targets in STAGE_KEYWORDS.items()
    ]
    fn.__signature__ = sig.replace(parameters=head + fields)  # type: ignore[attr-defined]
    return fn


def choices() -> Dict[str, Tuple[str, ...]]:
    """The fields that take one of a few words, and those words."""
    from ..options import MODES
    from ..search import COMPAT_MODES, DIAGONALS, HEURISTICS
    from .samples import LOG_SAMPLES

    return {
        "executor": EXECUTORS,
        "mode": MODES,
        "heuristic": HEURISTICS,
        "diagonal": DIAGONALS,
        "compat": COMPAT_MODES,
        "log_samples": LOG_SAMPLES,
    }


def check_types(o: RunOptions) -> None:
    """Each field of ``o`` of its kind (``stage_config.checked``), refused in
    one line naming it; whole numbers and numbers of any numeric type are
    stored as int and float. The stages' configs check their own."""
    words = choices()
    for f in dataclasses.fields(o):
        name, value = f.name, getattr(o, f.name)
        if (value is None and f.default is None) or name in ("llm", "vlm"):
            continue
        if name == "prices":
            if not isinstance(value, dict):
                raise InputError(
                    f'{option(name, value)}: a dict {{"llm": (price_in, price_out), ...}}, not {type(value).__name__}'
                )
            continue
        kind = (
            "switch"
            if name in SWITCHES
            else "whole"
            if name in WHOLE_NUMBERS
            else "number"
            if name in NUMBERS
            else "path"
            if name in PATHS
            else "text"
        )
        object.__setattr__(o, name, checked(name, value, kind))
        if name in words and value not in words[name]:
            raise InputError(f"{option(name, value)} is not one of {', '.join(words[name])}")
