"""Files in and out, the one way: atomic writes, YAML loading, one-line validation errors.

- Atomic writes: everything the project writes goes to a temp path beside the target,
  `.STEM.partial-XXXXXXXX.SUFFIX` (one naming scheme; the random part lets several processes
  write the same file at once, the suffix is kept so writers that pick a format from it,
  imageio for one, still work), and is renamed over the target only when complete. A crash or
  an exception leaves no file under the final name and no temp file behind. A folder written
  in place (a rosbag2) is staged at `partial_path(target)`, `.STEM.partial.SUFFIX`.
- Secrets: text written by `write_text_atomic`, `write_json_atomic` and `write_lines_atomic`
  has the values of secret environment variables redacted (`secrets.redact`), whatever
  brought them in (a server that echoes the API key in its answer or its error).
- YAML: `load_yaml_mapping(path, what)` reads one mapping; every failure is an `InputError`
  whose message is one line naming the file. A document whose aliases expand to more than
  MAX_YAML_VALUES values (a "billion laughs" file) is refused before it is built.
- Validation: `format_validation_error(source, error, model)` folds a pydantic error into one
  line per problem, naming the source, the field and, for an unknown key, the allowed keys.

This module imports nothing else of vlm_social_nav but `vlm_social_nav.secrets`.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from vlm_social_nav.secrets import redact, secret_values


class InputError(ValueError):
    """Bad input from outside (a file, a field, a value): the message is meant for the user."""


def partial_path(path: str | Path) -> Path:
    """The temp path a file (or folder) is written to before it is renamed to `path`."""
    path = Path(path)
    return path.with_name(f".{path.stem}.partial{path.suffix}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield the temp path to write `path` through; renamed over `path` on success.

    The parent folder is created. On any exception (KeyboardInterrupt included) the temp file
    or folder is removed and the target is left as it was.

        with atomic_path(out / "episode.mp4") as tmp:
            write_video(tmp)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.stem}.partial-", suffix=path.suffix
    )
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; a written file gets the usual mode
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` atomically, secrets redacted."""
    with atomic_path(path) as tmp:
        tmp.write_text(redact(text), encoding="utf-8")


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write `data` to `path` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_json_atomic(
    path: str | Path,
    data: Any,
    indent: int | None = 1,
    default: Callable[[Any], Any] | None = None,
    newline: bool = True,
) -> None:
    """Write `data` as JSON (sorted keys, so equal data gives equal bytes) atomically."""
    text = json.dumps(data, indent=indent, sort_keys=True, default=default)
    write_text_atomic(path, text + ("\n" if newline else ""))


def write_lines_atomic(path: str | Path, lines: Iterator[str] | list[str]) -> None:
    """Write one line per item (a newline added to each) atomically: JSONL, CSV bodies;
    secrets redacted."""
    secrets = secret_values()
    with atomic_path(path) as tmp, tmp.open("w", encoding="utf-8") as f:
        for line in lines:
            f.write(redact(line, secrets))
            f.write("\n")


def load_yaml(path: str | Path, what: str = "file") -> Any:
    """The YAML (or JSON) document in `path`; InputError naming the file otherwise."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, expected a {what}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: {what} is not UTF-8 text") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    try:
        loader = yaml.SafeLoader(text)
        try:
            node = loader.get_single_node()
            if node is not None and _expanded_size(node, {}) > MAX_YAML_VALUES:
                raise InputError(
                    f"{path}: the YAML expands to more than {MAX_YAML_VALUES} values "
                    f"(aliases of aliases): not a {what}"
                )
            return None if node is None else loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not valid YAML: {one_line(str(exc))}") from None


MAX_YAML_VALUES = 1_000_000  # a config file's values once aliases are expanded


def _expanded_size(node: Any, sizes: dict[int, int]) -> int:
    """How many values `node` holds with its aliases expanded (each node counted once per
    reference; linear in the distinct nodes, so a 'billion laughs' file costs nothing)."""
    import yaml

    key = id(node)
    if key not in sizes:
        sizes[key] = 0  # a recursive alias counts nothing more
        if isinstance(node, yaml.SequenceNode):
            size = 1 + sum(_expanded_size(child, sizes) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            size = 1 + sum(
                _expanded_size(k, sizes) + _expanded_size(v, sizes) for k, v in node.value
            )
        else:
            size = 1
        sizes[key] = size
    return sizes[key]


def load_yaml_mapping(path: str | Path, what: str = "file") -> dict[str, Any]:
    """A YAML file holding one mapping (an empty file is {}); InputError otherwise."""
    data = load_yaml(path, what)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(
            f"{path}: expected a mapping of {what} fields at the top level, "
            f"got {type(data).__name__}"
        )
    return data


def one_line(text: str) -> str:
    """Fold a (multi-line) message onto one line."""
    return " ".join(str(text).split())


def _model_at(model: type[BaseModel] | None, loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model that holds the field at `loc` (for listing allowed keys)."""
    return _walk(model, loc)[1]


def _walk(
    model: type[BaseModel] | None, loc: tuple[Any, ...]
) -> tuple[tuple[Any, ...], type[BaseModel] | None]:
    """(`loc` less the tags pydantic adds for a discriminated union's member, the model that
    holds the field at `loc`)."""
    kept: list[Any] = []
    candidates = [model] if model is not None else []
    for part in loc:
        here = next((m for m in candidates if part in m.model_fields), None)
        if here is not None:
            candidates = _inner_models(here.model_fields[part].annotation)
        elif isinstance(part, str) and len(candidates) > 1:
            tagged = [m for m in candidates if _has_tag(m, part)]
            if tagged:
                candidates = tagged[:1]
                continue  # a union member's tag: not a field of the file
        kept.append(part)  # a list index, a dict key or a field: stay on the item's model
    return tuple(kept), (candidates[0] if candidates else None)


def _inner_models(annotation: Any) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in getattr(annotation, "__args__", ()) for m in _inner_models(arg)]


def _has_tag(model: type[BaseModel], tag: str) -> bool:
    """Whether a field of `model` is a Literal that allows only `tag` (a union's tag)."""
    fields = model.model_fields.values()
    return any(getattr(f.annotation, "__args__", None) == (tag,) for f in fields)


def format_validation_error(
    source: str,
    error: ValidationError,
    model: type[BaseModel] | None = None,
    sep: str = ".",
    show_input: bool = False,
) -> str:
    """One line per problem: "SOURCE: field 'PATH': MESSAGE" (an unknown key lists the allowed
    keys of `model`'s sub-model at that place; a missing one says so). `sep` joins the path
    (ROS 1 parameters use "/"); `show_input` adds the offending value."""
    lines = []
    for item in error.errors():
        raw = tuple(p for p in item["loc"] if p not in ("function-after", "function-before"))
        loc = _walk(model, raw)[0]
        path = sep.join(str(p) for p in loc) or "<top level>"
        message = item["msg"]
        if item["type"] == "extra_forbidden":
            parent = _model_at(model, raw[:-1])
            if parent is not None:
                message += f"; allowed keys: {', '.join(parent.model_fields)}"
        elif item["type"] == "missing":
            message = "required field is missing"
        elif show_input:
            message += f" (got {item.get('input')!r})"
        lines.append(f"{source}: field '{path}': {one_line(message)}")
    return "\n".join(lines)


def validate_model(model: type[BaseModel], data: Any, source: str) -> Any:
    """`model.model_validate(data)`; InputError with `format_validation_error`'s lines."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a mapping of {model.__name__} fields")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(source, exc, model)) from None
