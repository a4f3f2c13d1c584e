"""The failures a user can cause and fix: each message is one line naming the key or the file.

Stage CLIs print these as ``<stage>: error: <message>`` and exit 1; anything else is a bug and
keeps its traceback.
"""


class PipelineError(Exception):
    """An expected failure caused by params or input files."""


class ConfigError(PipelineError, ValueError):
    """Bad params: names the file and the key."""


class MazeError(ConfigError):
    """A maze layout that cannot be used: says what is wrong and where."""


class DataError(PipelineError, ValueError):
    """A missing, truncated or corrupt input file: names the file."""


class TrainingError(PipelineError, RuntimeError):
    """Training diverged: says where, and what to change."""
