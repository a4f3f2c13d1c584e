"""The failures a user can cause and fix: each message is one line naming the key or the file.

Stage CLIs print these as ``<stage>: error: <message>`` and exit 1; anything else is a bug and
keeps its traceback.
"""


class PipelineError(Exception):
    """An expected failure caused by params or input files."""


class ConfigError(PipelineError, ValueError):
    """Bad params: names the file and the key."""


class MazeError(ConfigError):
    """A maze layout that cannot be used: says what is wrong and where; ``key`` is the task key it
    is about (``maze``, ``thin_walls``)."""

    def __init__(self, message: str, key: str = "maze") -> None:
        super().__init__(message)
        self.key = key


class DataError(PipelineError, ValueError):
    """A missing, truncated or corrupt input file: names the file."""


class TrainingError(PipelineError, RuntimeError):
    """Training diverged: says where, and what to change."""


def first_line(err: BaseException, limit: int = 200) -> str:
    """The first line of an exception's message (its type name if it has none), for one-line errors;
    a first line that ends in a colon gets the next one too (``Error(s) in loading state_dict for
    CPC: Missing key(s) ...``), and a cut one ends in an ellipsis."""
    lines = [line.strip() for line in str(err).strip().splitlines() if line.strip()]
    if not lines:
        return type(err).__name__
    text = f"{lines[0]} {lines[1]}" if lines[0].endswith(":") and len(lines) > 1 else lines[0]
    return text if len(text) <= limit else text[: limit - 1] + "…"
