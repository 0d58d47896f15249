"""One stage configuration: ``guidance.stage_config.parse_stage_spec`` is the
one reader of ``--llm`` / ``--vlm`` specs, a ``StageConfig`` holds a stage's
settings (the key's variable name, never the key), ``RunOptions`` nests one per
slot, and ``evaluate`` / ``estimate`` take the methods and the stages in each
of their forms with the same result."""

import ast
import dataclasses
import pickle
import re
from pathlib import Path

import pytest

from mmp_astar.bench import RunOptions, evaluate
from mmp_astar.bench.estimate import estimate
from mmp_astar.bench.generate.writer import generate
from mmp_astar.bench.methods import parse_methods
from mmp_astar.bench.tasks import planner_spec
from mmp_astar.cli.main import main
from mmp_astar.errors import InputError
from mmp_astar.guidance.factories import make_llm_stage, make_vlm_stage
from mmp_astar.guidance.offline.coarse import CoarseGuide
from mmp_astar.guidance.stage_config import StageConfig, parse_stage_spec

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "mmp_astar"


@pytest.mark.parametrize(
    "slot,text,kind,provider,model,parsed_text",
    [
        ("llm", None, "coarse", None, None, "coarse"),
        ("llm", "", "coarse", None, None, "coarse"),
        ("llm", "  coarse ", "coarse", None, None, "coarse"),
        ("llm", "none", "none", None, None, "none"),
        ("llm", "oracle:deadend:0.5", "oracle", None, None, "oracle:deadend:0.5"),
        ("llm", "openai:gpt-4o", "model", "openai", "gpt-4o", "openai:gpt-4o"),
        ("llm", "OpenAI:gpt-4o", "model", "openai", "gpt-4o", "OpenAI:gpt-4o"),
        ("llm", "ollama:qwen2.5:7b", "model", "ollama", "qwen2.5:7b", "ollama:qwen2.5:7b"),
        ("llm", "replay:openai:gpt-4o", "replay", "openai", "gpt-4o", "replay:openai:gpt-4o"),
        ("llm", "replay:ollama:qwen2.5:7b", "replay", "ollama", "qwen2.5:7b", "replay:ollama:qwen2.5:7b"),
        ("vlm", None, "clearance", None, None, "clearance"),
        ("vlm", "clearance", "clearance", None, None, "clearance"),
        ("vlm", "none", "none", None, None, "none"),
        ("vlm", "openai:gpt-4o-mini", "model", "openai", "gpt-4o-mini", "openai:gpt-4o-mini"),
        ("vlm", "replay:custom:m1", "replay", "custom", "m1", "replay:custom:m1"),
    ],
)
def test_every_spec_form(slot, text, kind, provider, model, parsed_text):
    parsed = parse_stage_spec(text, slot)
    assert (parsed.kind, parsed.provider, parsed.model, parsed.text) == (kind, provider, model, parsed_text)
    assert parsed.calls_model == (kind in ("model", "replay"))
    config = StageConfig(text, slot)
    assert config.parsed == parsed and config.text == parsed_text and config.spec == text
    if kind in ("model", "replay"):  # PROVIDER:MODEL as given, without replay:
        assert parsed.model_spec == (text[len("replay:") :] if kind == "replay" else text)


def test_the_oracle_spec_carries_its_kind_and_rate():
    assert parse_stage_spec("oracle:shuffled:0.25").oracle == ("shuffled", 0.25)
    stage = make_llm_stage("oracle:exact:0")
    assert (stage.kind, stage.rate, stage.name) == ("exact", 0.0, "oracle:exact:0")


BAD = [
    ("llm", "gpt4", "--llm 'gpt4': use coarse, none, replay:PROVIDER:MODEL or PROVIDER:MODEL"),
    ("llm", "clearance", "--llm 'clearance': use coarse, none, replay:PROVIDER:MODEL or PROVIDER:MODEL"),
    ("vlm", "coarse", "--vlm 'coarse': use clearance, none, replay:PROVIDER:MODEL or PROVIDER:MODEL"),
    ("llm", "replay:gpt4", "--llm 'replay:gpt4': use coarse, none, replay:PROVIDER:MODEL or PROVIDER:MODEL"),
    ("llm", "openai:", "--llm 'openai:': model spec 'openai:' has an empty model name"),
    ("vlm", "replay:openai:", "--vlm 'replay:openai:': model spec 'openai:' has an empty model name"),
    ("llm", ":gpt-4o", "--llm ':gpt-4o': model spec ':gpt-4o' has no provider (expected PROVIDER:MODEL)"),
    (
        "llm",
        "oracle:nope:0.5",
        "--llm 'oracle:nope:0.5': use oracle:KIND:RATE with KIND in exact, displaced, deadend, shuffled",
    ),
    (
        "llm",
        "oracle:deadend",
        "--llm 'oracle:deadend': use oracle:KIND:RATE with KIND in exact, displaced, deadend, shuffled",
    ),
    ("llm", "oracle:deadend:x", "--llm 'oracle:deadend:x': RATE must be a number in [0, 1]"),
    ("llm", "oracle:deadend:1.5", "--llm 'oracle:deadend:1.5': RATE must be a number in [0, 1]"),
    ("llm", "oracle:deadend:nan", "--llm 'oracle:deadend:nan': RATE must be a number in [0, 1]"),
    ("vlm", 5, "--vlm 5: a stage spec is a str, not int"),
]


@pytest.mark.parametrize("slot,text,message", BAD)
def test_a_bad_spec_is_one_line_naming_it(slot, text, message):
    """Every way in reads the spec with the one parser, so each says the same line."""
    make = make_llm_stage if slot == "llm" else make_vlm_stage
    ways = [
        lambda: parse_stage_spec(text, slot),
        lambda: StageConfig(text, slot) if isinstance(text, str) else parse_stage_spec(text, slot),
        lambda: make(text) if isinstance(text, str) else parse_stage_spec(text, slot),
        lambda: RunOptions(**{slot: text}) if isinstance(text, str) else parse_stage_spec(text, slot),
    ]
    for way in ways:
        with pytest.raises(InputError) as err:
            way()
        assert str(err.value) == message and "\n" not in message


def test_the_cli_says_the_parser_s_line(capsys, tmp_path):
    """mmp plan and mmp bench refuse a bad spec with the parser's line, before any map or dataset is read."""
    assert main(["plan", "--demo", "--llm", "gpt4"]) == 2
    assert capsys.readouterr().err.strip() == f"mmp: error: {BAD[0][2]}"
    missing = tmp_path / "no-dataset"
    assert main(["bench", "--dataset", str(missing), "--out", str(tmp_path / "o"), "--vlm", "coarse"]) == 2
    assert capsys.readouterr().err.strip() == f"mmp: error: {BAD[2][2]}"
    assert not (tmp_path / "o").exists()


def test_only_stage_config_reads_a_spec():
    """No module but stage_config takes a spec text apart: no test of its
    prefixes (``startswith("replay:")``, ``== "oracle:..."``) and no ``":" in
    spec``; the others ask the parser (a kind it gave may be compared)."""
    prefixes = ("replay:", "oracle:")

    def named_spec(node) -> bool:
        name = getattr(node, "id", None) or getattr(node, "attr", None) or ""
        return "spec" in name or name in ("llm", "vlm", "text")

    found = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "stage_config.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            hit = False
            if isinstance(node, ast.Call) and getattr(node.func, "attr", None) in ("startswith", "removeprefix"):
                hit = any(isinstance(a, ast.Constant) and str(a.value).startswith(prefixes) for a in node.args)
            elif isinstance(node, ast.Compare):
                sides = [node.left, *node.comparators]
                hit = any(isinstance(c, ast.Constant) and str(c.value).startswith(prefixes) for c in sides)
                hit |= (
                    isinstance(node.left, ast.Constant)
                    and node.left.value == ":"
                    and any(named_spec(c) for c in node.comparators)
                )
            if hit:
                found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert found == []


# ------------------------------------------------------------------ StageConfig


def test_stage_config_fields_are_checked_in_one_line():
    for kwargs, message in [
        (dict(timeout=0), "timeout=0.0 must be > 0 and at most 86400 seconds"),
        (dict(max_concurrency=0), "max_concurrency=0 must be within 1..1024"),
        (dict(retries=-1), "retries=-1 must be within 0..20"),
        (dict(cache_mode="off"), "cache_mode='off' is not one of rw, replay"),
        (dict(prompt="loud"), "prompt='loud' is not one of"),
        (dict(timeout="5"), "timeout='5': must be a number, not str"),
        (dict(cache=""), "cache='': a path is not empty and holds no NUL character"),
    ]:
        with pytest.raises(InputError, match="^" + re.escape(message)):
            StageConfig("openai:gpt-4o", "llm", **kwargs)
    with pytest.raises(InputError, match=re.escape("vlm_size=8 must be within 16..4096")):
        StageConfig(None, "vlm", size=8)
    with pytest.raises(InputError, match="prompt is a setting of the LLM stage"):
        StageConfig(None, "vlm", prompt="standard")
    with pytest.raises(InputError, match="vlm_size is a setting of the VLM stage"):
        StageConfig(None, "llm", size=512)
    with pytest.raises(InputError, match="stage slot 'gpu' is not one of llm, vlm"):
        StageConfig(None, "gpu")


def test_a_key_is_never_held_where_its_variable_name_goes():
    key = "sk-proj-0b7c4e19d2a6f853"
    for value in (key, key.encode(), "MY KEY"):
        with pytest.raises(InputError) as err:
            StageConfig("openai:gpt-4o", "llm", key_env=value)
        assert str(err.value).startswith("llm_key_env: ")
        assert key not in str(err.value) and "MY KEY" not in str(err.value)
    config = StageConfig("openai:gpt-4o", "vlm", key_env="MMP_TEST_KEY", base_url="http://127.0.0.1:9/v1")
    assert [f.name for f in dataclasses.fields(config) if "key" in f.name] == ["key_env"]
    spec = planner_spec(parse_methods("mmp-astar", alpha=0.7, sweep=False), llm=config.replace(slot="llm"), vlm=config)
    assert spec is not None and pickle.loads(pickle.dumps(spec)) == spec  # what a worker gets: data only
    assert spec.vlm.key_env == "MMP_TEST_KEY"


def test_stage_config_client_settings_and_endpoint():
    config = StageConfig("replay:ollama:qwen2.5:7b", "llm", timeout=30, max_concurrency=3, retries=1)
    settings = config.client_settings()
    assert (settings.max_retry_time_s, settings.read_timeout_s, settings.connect_timeout_s) == (30, 30, 10)
    assert (settings.max_concurrency, settings.max_retries) == (3, 1)
    assert config.endpoint_url == "http://127.0.0.1:11434/v1"  # the provider's preset
    assert config.replace(base_url="http://10.0.0.2:8000/v1").endpoint_url == "http://10.0.0.2:8000/v1"
    assert StageConfig("coarse").endpoint_url is None
    assert StageConfig.of(None, "vlm") == StageConfig(None, "vlm")
    assert StageConfig.of("none", "vlm").parsed.kind == "none"
    with pytest.raises(InputError, match="vlm: a StageConfig of the llm slot"):
        StageConfig.of(StageConfig(), "vlm")


# ------------------------------------------------------------------ RunOptions nests the stages


def test_run_options_nest_one_stage_config_per_slot():
    fields = [f.name for f in dataclasses.fields(RunOptions)]
    assert len(fields) <= 24 and {"llm", "vlm"} <= set(fields)
    assert not {"prompt", "timeout", "cache", "llm_base_url", "vlm_size"} & set(fields)
    o = RunOptions(llm="openai:gpt-4o", llm_base_url="http://127.0.0.1:9/v1", timeout=20, vlm_size=512)
    assert o.llm == StageConfig("openai:gpt-4o", "llm", base_url="http://127.0.0.1:9/v1", timeout=20)
    assert o.vlm == StageConfig(None, "vlm", timeout=20, size=512)
    assert (o.llm_base_url, o.vlm_size, o.prompt) == ("http://127.0.0.1:9/v1", 512, None)  # read back by keyword
    given = StageConfig("openai:gpt-4o", "llm", timeout=20)
    assert RunOptions(llm=given).llm == o.llm.replace(base_url=None)  # a config given whole
    assert RunOptions(llm=given).vlm.timeout is None  # the keyword sets both slots, a config its own
    with pytest.raises(InputError, match=re.escape("timeout given twice: 20.0 in the llm StageConfig, 30")):
        RunOptions(llm=given, timeout=30)
    with pytest.raises(InputError, match="share the run's cache"):
        RunOptions(llm=StageConfig(cache="a.sqlite"), vlm=StageConfig(slot="vlm", cache="b.sqlite"))
    with pytest.raises(InputError, match=re.escape("llm: a stage spec (str) or a StageConfig, not CoarseGuide")):
        RunOptions(llm=CoarseGuide())
    # evaluate's keywords replace a field of the configs given in options.
    replaced = RunOptions.of(RunOptions(llm=given), {"timeout": 30, "limit": 2}, "evaluate")
    assert (replaced.llm.timeout, replaced.vlm.timeout, replaced.llm.spec, replaced.limit) == (
        30,
        30,
        "openai:gpt-4o",
        2,
    )


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("stages") / "complexity"
    generate("complexity", 1, 7, root)
    return root


def test_evaluate_takes_the_methods_and_stages_in_each_form(dataset):
    from mmp_astar.guidance.planner import Method

    def rows(ev):
        return [{k: v for k, v in r.items() if not k.endswith("_ms")} for r in ev.rows]

    text = evaluate(dataset, "astar,mmp-astar@0.8", llm="oracle:displaced:0.5", vlm="none", limit=3)
    as_names = evaluate(dataset, ["astar", "mmp-astar@0.8"], llm="oracle:displaced:0.5", vlm="none", limit=3)
    as_methods = evaluate(
        dataset,
        [Method("astar", "astar"), Method("mmp-astar@0.8", "mmp-astar", alpha=0.8)],
        options=RunOptions(llm=StageConfig("oracle:displaced:0.5"), vlm=StageConfig("none", "vlm"), limit=3),
    )
    assert rows(text) == rows(as_names) == rows(as_methods) and len(rows(text)) == 6
    assert {r["method"] for r in rows(text)} == {"astar", "mmp-astar@0.8"}
    # A different stage gives different waypoints: the config reached the planner.
    other = evaluate(dataset, "astar,mmp-astar@0.8", llm="oracle:exact:0", vlm="none", limit=3)
    assert [r["operations"] for r in rows(other)] != [r["operations"] for r in rows(text)]


def test_the_dry_run_reads_the_stages_as_the_run_does(dataset):
    url = "http://127.0.0.1:9/v1"
    by_keywords = estimate(dataset, "mmp-astar", llm="openai:gpt-4o-mini", llm_base_url=url, vlm="none", cache="off")
    by_config = estimate(
        dataset,
        "mmp-astar",
        llm=StageConfig("openai:gpt-4o-mini", "llm", base_url=url, cache="off"),
        vlm=StageConfig("none", "vlm", cache="off"),
    )
    assert [s.stage for s in by_config.stages] == ["llm", "vlm"]
    llm, vlm = by_config.stages
    assert (llm.endpoint, llm.model, llm.provider, llm.replay, llm.offline) == (
        url,
        "gpt-4o-mini",
        "openai",
        False,
        False,
    )
    assert [dataclasses.asdict(s) for s in by_keywords.stages] == [dataclasses.asdict(s) for s in by_config.stages]
    assert vlm.offline and vlm.spec == "none"


def test_plan_query_takes_the_stages_in_each_form():
    """None, spec texts, StageConfigs and stage objects give the same
    results, each what the guidance and its search give taken one step at a
    time, and what a Planner of that one method gives."""
    import mmp_astar
    from mmp_astar.guidance.guiding import guide_query
    from mmp_astar.guidance.offline.clearance import ClearanceFilter
    from mmp_astar.guidance.planner import Method, Planner, plan_query, run_search, seen_by

    scene = mmp_astar.load_map(mmp_astar.demo_scene_path())
    q = scene.queries[0]
    methods = [
        Method("astar", "astar"),
        Method("llm-astar", "llm-astar"),
        Method("mmp-astar@0.8", "mmp-astar", alpha=0.8, decay="normalised"),
    ]

    def records(results):
        return [{k: v for k, v in r.to_dict().items() if k != "timings"} for r in results]

    guidance = guide_query(scene, q.start, q.goal, CoarseGuide(), ClearanceFilter())
    by_steps = [
        Planner(method="astar").plan(scene, q.start, q.goal),
        run_search(scene, seen_by(guidance, methods[1]), guided=True, options={"mode": "reference"}),
        run_search(
            scene, seen_by(guidance, methods[2]), guided=True, options={"mode": "reference", "decay": "normalised"}
        ),
    ]
    expected = records(by_steps)
    assert records(Planner(method=m).plan(scene, q.start, q.goal) for m in methods) == expected
    assert expected[2]["method"] == "mmp-astar@0.8" and (expected[2]["alpha"], expected[2]["decay"]) == (
        0.8,
        "normalised",
    )
    for stages in (
        None,
        ("coarse", "clearance"),
        (StageConfig("coarse"), StageConfig("clearance", "vlm")),
        (CoarseGuide(), ClearanceFilter()),
    ):
        assert records(plan_query(scene, q.start, q.goal, methods, stages)) == expected, stages
    other = plan_query(scene, q.start, q.goal, methods, ("oracle:displaced:0.5", "none"))
    assert records(other) != expected and other[1].llm == "oracle:displaced:0.5"
