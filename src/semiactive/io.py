"""Small file helpers: atomic writes, so no existing output is replaced by a partial one."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

__all__ = [
    "atomic_path",
    "write_text_atomic",
    "write_bytes_atomic",
    "write_json_atomic",
    "dumps_toml",
    "read_text",
    "read_toml",
]


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary file name beside ``path``; rename it onto ``path`` only on success."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def write_json_atomic(path: str | Path, obj) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically (NaN written as ``null``)."""
    write_text_atomic(path, json.dumps(_nan_to_none(obj), indent=2) + "\n")


def _nan_to_none(obj):
    if isinstance(obj, float) and obj != obj:
        return None
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_nan_to_none(v) for v in obj]
    return obj


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        v = float(v) if isinstance(v, float) else v
        if isinstance(v, float) and v != v:
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def dumps_toml(data: dict, comments: dict[str, str] | None = None, _prefix: str = "") -> str:
    """A small TOML writer for nested dicts of numbers, strings and lists (tomllib reads it).

    ``comments`` maps a key to an end-of-line comment (e.g. its unit).
    """
    comments = comments or {}
    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            c = f"  # {comments[k]}" if k in comments else ""
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}{c}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = f"{_prefix}{_toml_key(k)}"
        out += f"\n[{name}]\n" + dumps_toml(v, comments, _prefix=f"{name}.")
    return out


def read_text(path: str | Path) -> str:
    """The text of a user's file, or :class:`~semiactive.errors.InputError` naming the file."""
    from .errors import InputError

    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a file") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None


def read_toml(path: str | Path) -> dict:
    """A user's TOML file as a dict, or :class:`~semiactive.errors.InputError` naming it."""
    import tomllib

    from .errors import InputError

    try:
        return tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
