"""The README's examples as the tests read them: its Python blocks, and the
shell lines of its Use and Benchmarks sections (tests/project/test_readme_*.py)."""

import re
import shlex

from repo_paths import REPO


def python_blocks(markdown: str):
    return re.findall(r"```python\n(.*?)```", markdown, re.S)


def readme_use_commands():
    """The shell lines of the README's Use section (its indented `mmp` / `mmp_plan` lines)."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Use") : text.index("From Python:")]
    lines = [line.strip() for line in section.splitlines() if line.startswith(("    mmp ", "    mmp_plan "))]
    return [shlex.split(line.split("  #")[0]) for line in lines]


def readme_benchmark_commands():
    """The `mmp` lines of the README's Benchmarks section, continuation lines joined."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("### Benchmarks") : text.index("The same from Python:")]
    joined = section.replace("\\\n", " ")
    lines = [line.strip() for line in joined.splitlines() if line.startswith("    mmp ")]
    return [shlex.split(line.split("  #")[0]) for line in lines]
