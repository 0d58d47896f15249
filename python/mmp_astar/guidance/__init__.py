"""The two model stages and what they need (map -> text and pictures -> models
-> waypoints): stage types (``stages``), prompts, the HTTP client
(``client``, composed of ``transport``, ``retry`` and ``secrets``) and its
response cache, reply parsing, the offline stand-ins (``offline``), the
oracles, the stage configuration (``stage_config``: the one reader of stage
specs), the stage factories, one query's guidance (``guiding``: the one
place the stages run) and ``plan_query``, which plans methods on it (its
convenience: ``Planner``). Nothing here imports ``mmp_astar.bench`` or
``mmp_astar.cli``.

The names below are loaded on first use, so that importing one module of
the package (say ``guidance.stages``) does not import the others.
"""

from importlib import import_module

_EXPORTS = {
    "Endpoint": "factories",
    "make_llm_stage": "factories",
    "make_vlm_stage": "factories",
    "DEFAULT_ALPHA": "planner",
    "DEFAULT_DECAY": "planner",
    "METHODS": "planner",
    "Planner": "planner",
    "PlanResult": "planner",
    "plan_query": "planner",
    "Method": "planner",
    "Proposal": "stages",
    "Selection": "stages",
    "StageConfig": "stage_config",
    "parse_stage_spec": "stage_config",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
