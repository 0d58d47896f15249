"""The package version, in one place: the wheel's metadata (pyproject.toml
reads it with scikit-build-core's regex provider), ``mmp --version``,
``mmp_plan --version`` (CMake gets it from the build, or reads this file),
run.json and the reports all take it from here."""

__version__ = "0.1.0"
