"""ROS map_server maps written by hand for the tests (a P5 PGM and its
YAML), and the `mmp_plan` binary run on one: shared by the ROS tests of
tests/cli, tests/core and tests/native."""

from __future__ import annotations

import subprocess
from pathlib import Path

from run_helpers import mmp_plan_binary


def run_plan(*args):
    return subprocess.run([mmp_plan_binary(), *map(str, args)], capture_output=True, text=True, timeout=60)


def write_map(folder: Path, rows, yaml_lines, name="m", pgm: bytes = b"") -> str:
    """A P5 PGM (maxval 255, first row = top) and its YAML; `pgm` replaces the image bytes."""
    height, width = len(rows), len(rows[0]) if rows else 0
    data = pgm or b"P5\n%d %d\n255\n" % (width, height) + bytes(v for row in rows for v in row)
    (folder / f"{name}.pgm").write_bytes(data)
    (folder / f"{name}.yaml").write_text(f"image: {name}.pgm\n" + "".join(line + "\n" for line in yaml_lines))
    return str(folder / f"{name}.yaml")
