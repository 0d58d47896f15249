"""MMP-A*: LLM/VLM-guided A* path planning on 2-D occupancy grids.

The search runs in the native core (``mmp_astar._core``); this package adds
map loading, the model stages (prompts, client, parsing, cache), rendering
and the pipeline around it.
"""
