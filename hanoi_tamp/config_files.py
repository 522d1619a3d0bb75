"""Reading JSON/YAML files into pydantic models, with one-line errors naming file and field."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from hanoi_tamp.errors import BadInputError

Model = TypeVar("Model", bound=BaseModel)


def describe_validation_error(error: ValidationError) -> str:
    """The first validation error as ``field.path: message (got value)``, on one line."""
    first = error.errors()[0]
    where = ".".join(str(part) for part in first["loc"])
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] == "value_error":
        # Our own validators' messages already name the fields (and values) involved.
        text = f"{where}: {message}" if where else message
    elif first["type"] == "missing":
        text = f"{where}: {message}"
    else:
        text = f"{where or 'top level'}: {message} (got {first['input']!r:.60})"
    return " ".join(text.split())


def read_model_file(
    path: Path | str, model: type[Model], what: str, example: str | None = None
) -> Model:
    """Parse ``path`` (JSON for ``.json``, YAML otherwise) and validate it as ``model``.

    Raises :class:`BadInputError` with one line: the file, and the first thing wrong
    (unreadable, not JSON/YAML, or the field and what is expected there).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise BadInputError(f"cannot read {what} file {path}: {error.strerror}") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as error:
        summary = " ".join(str(error).split())
        raise BadInputError(f"{path}: not valid JSON/YAML: {summary}") from None
    try:
        return model.model_validate(data)
    except ValidationError as error:
        hint = f" (expected e.g. {example})" if example else ""
        raise BadInputError(f"{path}: {describe_validation_error(error)}{hint}") from None
