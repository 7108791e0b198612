"""Writing results so that what is on disk is always whole and valid.

* :class:`ResultFolder`: a command's outputs are written into a temporary sibling folder and
  put in place by one rename when all are written, so a result folder is replaced whole or
  not at all (the previous one survives an error, Ctrl-C or a killed process until then). It
  holds a ``manifest.json`` (command, version, every file's size and SHA-256).
* :func:`atomic_path` and friends: the same for a single file.
* :func:`strict_json`: JSON that strict parsers read (no ``NaN``/``Infinity`` tokens: ``null``,
  and the reason under ``"undefined"``).

Errors name the user's paths, never the temporary ones.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from semiactive.core.errors import InputError

__all__ = [
    "MANIFEST",
    "ResultFolder",
    "atomic_path",
    "check_not_inside_result",
    "check_output_dir",
    "result_folder_holding",
    "verify_result_folder",
    "dumps_toml",
    "read_text",
    "read_toml",
    "strict_json",
    "write_bytes_atomic",
    "write_json_atomic",
    "write_text_atomic",
]

MANIFEST = "manifest.json"
"""The file that marks a folder as a semiactive result and lists what it holds."""
STUDY = "study.json"
"""The file that marks a folder as a semiactive sweep (:mod:`semiactive.studies.sweep`): a result
folder too, written chunk by chunk, so nothing is written inside it either."""
JUNK = frozenset({".DS_Store", "Thumbs.db", "desktop.ini"})
"""Files a file browser may add to any folder: replaced with a result folder, never a reason
to refuse one."""
_PARTIAL = ".partial-"
_OLD = ".old-"
_PROBE = ".probe-"


def _write_error(path, exc: OSError, temp: Path | None = None,
                 final: Path | None = None) -> InputError:  # fmt: skip
    """One line naming the user's ``path``: the system's reason, with the temporary name
    ``temp`` (if the reason quotes it) replaced by the ``final`` one."""
    reason = os.strerror(exc.errno) if exc.errno else str(exc)
    if temp is not None:
        reason = reason.replace(str(temp), str(final))
    return InputError(f"cannot write {path} ({reason})".replace("\n", " "))


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary file name beside ``path``; rename it onto ``path`` only on success
    (errors name ``path``)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path} is a directory; a file is expected")
    _sweep_stale(path)
    tmp = path.with_name(f".{path.name}{_PARTIAL}{os.getpid()}")
    try:
        try:
            yield tmp
            os.replace(tmp, path)
        except OSError as exc:
            raise _write_error(path, exc, tmp, path) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def write_json_atomic(path: str | Path, obj) -> None:
    """Write ``obj`` as strict JSON (:func:`strict_json`) to ``path`` atomically."""
    write_text_atomic(path, strict_json(obj))


def _finite(obj, where: str, undefined: dict):
    if isinstance(obj, float) and not math.isfinite(obj):
        undefined.setdefault(where, "NaN (undefined)" if obj != obj else f"{obj} (overflow)")
        return None
    if isinstance(obj, dict):
        return {k: _finite(v, f"{where}.{k}" if where else str(k), undefined)
                for k, v in obj.items()}  # fmt: skip
    if isinstance(obj, list | tuple):
        return [_finite(v, f"{where}[{i}]", undefined) for i, v in enumerate(obj)]
    if hasattr(obj, "item") and hasattr(obj, "dtype"):  # a NumPy scalar
        return _finite(obj.item(), where, undefined)
    return obj


def strict_json(obj: dict, reasons=None) -> str:
    """Indented JSON of ``obj`` that strict parsers accept.

    Every NaN or infinite number becomes ``null`` and its place (``"a.b[2]"``) is listed in a
    top-level ``"undefined"`` table with its reason: ``reasons(place)`` (a function returning
    a reason or ``None``) if it gives one, else what the value was. NumPy scalars become plain
    numbers.
    """
    undefined: dict[str, str] = {}
    clean = _finite(obj, "", undefined)
    if undefined:
        if not isinstance(clean, dict):
            raise TypeError("strict_json: a top-level dict is needed to list undefined values")
        clean["undefined"] = {k: (reasons(k) if reasons else None) or v
                              for k, v in undefined.items()}  # fmt: skip
    return json.dumps(clean, indent=2, allow_nan=False) + "\n"


# -- result folders -----------------------------------------------------------------------------
def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stale(path: Path, kind: str) -> list[Path]:
    """The siblings ``.{name}{kind}{pid}-...`` of ``path`` whose process is gone, oldest first."""
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return []
    prefix = f".{path.name}{kind}"
    out = []
    for p in parent.glob(glob.escape(prefix) + "*"):
        pid, _, stamp = p.name[len(prefix) :].partition("-")
        if pid.isdigit() and not _alive(int(pid)):
            out.append((int(stamp) if stamp.isdigit() else 0, p))
    return [p for _, p in sorted(out)]


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            p.unlink()


def _sweep_stale(path: Path) -> None:
    """Tidy up after killed runs (their process is gone): a previous result that a run killed
    between its two renames left aside (only where the atomic exchange is not available) is
    put back if ``path`` is missing; temporary folders and files are removed."""
    olds = _stale(path, _OLD)
    if olds and not path.exists():
        with contextlib.suppress(OSError):
            os.rename(olds.pop(), path)  # the newest one is the result that was replaced
    for p in olds + _stale(path, _PARTIAL) + _stale(path, _PROBE):
        _remove(p)


def _read_manifest(path: Path) -> dict | None:
    """The manifest of a semiactive result folder, or None if there is no valid one."""
    with contextlib.suppress(OSError, ValueError):
        doc = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
        if (isinstance(doc, dict) and "semiactive" in doc and isinstance(doc.get("command"), str)
                and isinstance(doc.get("files"), dict)):  # fmt: skip
            return doc
    return None


def result_folder_holding(path: str | Path) -> Path | None:
    """The semiactive result folder (with a :data:`MANIFEST`) or sweep folder (with a
    :data:`STUDY`) that ``path`` lies inside, or None."""
    for outer in Path(path).resolve().parents:
        if _read_manifest(outer) is not None or (outer / STUDY).is_file():
            return outer
    return None


def check_not_inside_result(path: str | Path, option: str = "--out") -> None:
    """:class:`InputError` if ``path`` lies inside a result or sweep folder (it would hold a file
    its manifest does not list, and could no longer be replaced whole)."""
    outer = result_folder_holding(path)
    if outer is not None:
        raise InputError(f"{option} {path}: is inside the result folder {outer}, which is "
                         "replaced whole; choose a place outside it")  # fmt: skip


def check_output_dir(path: str | Path, option: str = "--out",
                     legacy: frozenset[str] = frozenset()) -> Path:  # fmt: skip
    """Check, before any work, that ``path`` can become a result folder: it does not exist, or
    it is a folder that is empty or holds a semiactive result (a :data:`MANIFEST` listing
    every file in it, besides result folders nested in it; or, written before manifests, only
    files named in ``legacy``), so that replacing it loses nothing else; it is not inside
    another result folder (which would then hold a file its manifest does not list); and a
    folder can be created beside it. :class:`InputError` otherwise.
    """
    path = Path(path)
    here = Path.cwd().resolve()
    if path.name in ("", ".", "..") or path.resolve() in (here, *here.parents):
        raise InputError(f"{option} {path}: the current folder or one above it cannot be a "
                         "result folder (it is replaced whole); name a new folder")  # fmt: skip
    if path.is_symlink():
        raise InputError(f"{option} {path}: is a symbolic link; give the folder itself")
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: is a file; a directory is expected")
    check_not_inside_result(path, option)
    if path.is_dir():
        entries = {p.name for p in path.iterdir()} - JUNK
        if entries:
            listed = set()
            manifest = _read_manifest(path)
            if manifest is not None:
                listed = {*manifest["files"], MANIFEST}
            elif legacy and entries == legacy:  # a whole result of a version before manifests
                listed = set(entries)
            nested = {n for n in entries - listed if _read_manifest(path / n) is not None}
            others = sorted(entries - listed - nested)  # (nested: written before they were
            # refused; a semiactive result, replaced with the folder)
            if not listed and not others:
                raise InputError(f"{option} {path}: holds result folders ("
                                 f"{', '.join(sorted(nested)[:3])}) but is not one itself; "
                                 "choose a new folder")  # fmt: skip
            if not listed or others:
                shown = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
                raise InputError(f"{option} {path}: the folder holds files semiactive did not "
                                 f"write ({shown}); choose a new folder or empty it")  # fmt: skip
    parent = path.parent if str(path.parent) else Path(".")
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise InputError(f"{option} {path}: {p} is a file, not a folder")
            try:  # can we create a folder there? (found now, not after a long run)
                probe = f".{path.name}{_PROBE}{os.getpid()}-"
                os.rmdir(tempfile.mkdtemp(prefix=probe, dir=p))
            except OSError as exc:
                raise _write_error(path, exc) from None
            break
    return path


def check_output_file(path: str | Path, option: str = "--out") -> Path:
    """Check, before any work, that the file ``path`` can be written: it is not a folder, not a
    read-only file, not inside a result folder, and in an existing folder where a file can be
    created (a probe file is made there and removed). :class:`InputError` otherwise."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{option} {p}: is a directory; a file is expected")
    check_not_inside_result(p, option)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} {p}: the folder {parent} does not exist")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"{option} {p}: the file is not writable")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.probe-", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option} {p}: cannot write in the folder {parent} "
                         f"({exc.strerror or exc})") from None  # fmt: skip
    return p


def _sha256(path: Path) -> str:
    """SHA-256 of a file, read a MB at a time."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verify_result_folder(path: str | Path) -> list[str]:
    """What is wrong with a result folder (empty list: it is whole): a missing or unreadable
    :data:`MANIFEST`, a listed file missing or with another size or SHA-256, a file not
    listed."""
    path = Path(path)
    try:
        files = json.loads((path / MANIFEST).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return [f"{path / MANIFEST}: missing or unreadable ({type(exc).__name__})"]
    problems = []
    for name, meta in files.items():
        p = path / name
        if not p.is_file():
            problems.append(f"{p}: listed but missing")
            continue
        if p.stat().st_size != meta.get("bytes") or _sha256(p) != meta.get("sha256"):
            problems.append(f"{p}: not the file the manifest lists")
    extra = sorted({q.name for q in path.iterdir()} - set(files) - {MANIFEST})
    problems += [f"{path / n}: not in the manifest"
                 + (" (a result folder nested in this one)" if _read_manifest(path / n) else "")
                 for n in extra]  # fmt: skip
    return problems


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one atomic step (Linux ``renameat2(RENAME_EXCHANGE)``); False
    where the system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return rc == 0


class ResultFolder:
    """Write a set of outputs as one folder, replaced whole or not at all.

    ``with ResultFolder(out, "simulate") as folder:`` then ``folder.write_text(name, text)``,
    ``folder.write_bytes``, ``folder.write_json`` or ``with folder.file(name) as p:`` for a
    writer that takes a path. Files go into a temporary sibling folder; on leaving the block
    without an error the manifest is written and the folder is put in place of ``out`` by one
    atomic rename (on Linux an atomic exchange when ``out`` exists; elsewhere the old folder is
    first renamed aside). On an error or Ctrl-C the temporary folder is removed and ``out`` is
    untouched; a killed process leaves it behind, and the next write to ``out`` removes it.

    Parameters
    ----------
    path : str or Path
        The result folder; checked by :func:`check_output_dir`.
    command : str
        What wrote it (recorded in the manifest).
    option : str
        The option that named it, for messages.
    legacy : frozenset of str
        File names the command wrote before manifests existed (such a folder is replaced).
    """

    def __init__(self, path: str | Path, command: str, option: str = "--out",
                 legacy: frozenset[str] = frozenset()) -> None:  # fmt: skip
        self.path = check_output_dir(path, option, legacy)
        self.option, self.legacy = option, legacy
        self.command = command
        self.files: dict[str, dict] = {}
        self._stage: Path | None = None

    def __enter__(self) -> ResultFolder:
        parent = self.path.parent if str(self.path.parent) else Path(".")
        try:
            parent.mkdir(parents=True, exist_ok=True)
            _sweep_stale(self.path)
            stage = parent / f".{self.path.name}{_PARTIAL}{os.getpid()}-{time.time_ns()}"
            stage.mkdir()
        except OSError as exc:
            raise _write_error(self.path, exc) from None
        self._stage = stage
        return self

    def _staged(self) -> Path:
        """The stage folder (only inside the with-block)."""
        if self._stage is None:
            raise RuntimeError("ResultFolder: write inside its with-block")
        return self._stage

    def _target(self, name: str) -> Path:
        stage = self._staged()
        if Path(name).name != name or name == MANIFEST:
            raise ValueError(f"ResultFolder: bad file name {name!r}")
        return stage / name

    @contextlib.contextmanager
    def file(self, name: str):
        """The path to write the file ``name`` to (errors name the final path)."""
        target = self._target(name)
        try:
            yield target
        except OSError as exc:
            raise _write_error(self.path / name, exc, self._stage, self.path) from None
        self.files[name] = {}

    def write_bytes(self, name: str, data: bytes) -> None:
        with self.file(name) as p:
            p.write_bytes(data)

    def write_text(self, name: str, text: str) -> None:
        with self.file(name) as p:
            p.write_text(text, encoding="utf-8")

    def write_json(self, name: str, obj, reasons=None) -> None:
        """Write ``obj`` as strict JSON (:func:`strict_json`)."""
        self.write_text(name, strict_json(obj, reasons))

    def _manifest(self) -> dict:
        from semiactive.core.version import __version__

        files = {}
        for name in sorted(self.files):
            p = self._staged() / name
            files[name] = {"bytes": p.stat().st_size, "sha256": _sha256(p)}
        return {"semiactive": __version__, "command": self.command,
                "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "files": files}  # fmt: skip

    def _publish(self) -> None:
        stage, path = self._staged(), self.path
        (stage / MANIFEST).write_text(strict_json(self._manifest()), encoding="utf-8")
        if not path.exists():
            os.rename(stage, path)
            return
        check_output_dir(path, self.option, self.legacy)  # still ours: nothing was added
        if _exchange(stage, path):
            shutil.rmtree(stage, ignore_errors=True)  # the stage now holds the old result
            return
        # no atomic exchange: set the old result aside, then put the new one in place; an error
        # or Ctrl-C in between puts the old one back (a kill: the next write does)
        old = path.with_name(f".{path.name}{_OLD}{os.getpid()}-{time.time_ns()}")
        os.rename(path, old)
        try:
            os.rename(stage, path)
        except BaseException:
            os.rename(old, path)
            raise
        shutil.rmtree(old, ignore_errors=True)

    def __exit__(self, exc_type, exc, tb) -> None:
        stage = self._stage
        try:
            if exc_type is None:
                try:
                    self._publish()
                except OSError as err:
                    raise _write_error(self.path, err) from None
        finally:
            if stage is not None and stage.exists():
                shutil.rmtree(stage, ignore_errors=True)
            self._stage = None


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
    """The text of a user's file, or :class:`~semiactive.core.errors.InputError` naming the file."""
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
    """A user's TOML file as a dict, or :class:`~semiactive.core.errors.InputError` naming it."""
    import tomllib

    try:
        return tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
