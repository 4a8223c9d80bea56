"""Files in and out, done once for every command: atomic writes, checked reads, masked URLs.

Every output lcpersona writes (traces, summaries, tables, figures, JSONL, caches) goes to a
temporary file in the destination folder, is flushed and fsynced, and is then renamed over the
destination: a reader (or a full disk, or a kill) sees the old file or the new one, never half of
one. A write that fails raises :class:`~lcpersona.errors.OutputError` naming the path and the
reason, and leaves nothing behind.

Reads of user files go through :func:`read_text`, which turns a missing, unreadable, binary,
non-UTF-8 or empty file into one error naming the file and what was wrong.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any, TypeVar
from urllib.parse import urlsplit

from lcpersona.errors import LcPersonaError, OutputError

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_file",
    "check_url",
    "describe_os_error",
    "forget_created",
    "mask_secrets",
    "mask_url",
    "parse_json",
    "prepare_output_dir",
    "read_csv",
    "read_text",
    "remove_empty_created",
    "save_figure",
]

E = TypeVar("E", bound=LcPersonaError)


def describe_os_error(exc: OSError) -> str:
    """'No space left on device' (the strerror, or the exception text when there is none)."""
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    return (exc.strerror or str(exc) or type(exc).__name__).rstrip(".")


#: folders :func:`prepare_output_dir` created in this process, outermost first: a command that
#: fails removes those still empty (:func:`remove_empty_created`), so a failure leaves no trace
_CREATED: list[Path] = []


def remove_empty_created() -> None:
    """Remove the folders this process created for outputs that are still empty (innermost first)."""
    while _CREATED:
        d = _CREATED.pop()
        with contextlib.suppress(OSError):
            d.rmdir()  # only an empty folder goes


def forget_created() -> None:
    """The command is over: what it created is its output (in a long-lived process, such as a
    server, folders of an earlier request are not touched by a later failure)."""
    _CREATED.clear()


def prepare_output_dir(path: str | Path, *, what: str = "output folder") -> Path:
    """Create ``path`` (and its parents) as a writable folder; an existing file there, or a place
    that cannot hold one, is an :class:`OutputError`."""
    d = Path(path)
    if d.exists() and not d.is_dir():
        raise OutputError(f"{d}: the {what} is an existing file, not a folder; give a folder path.")
    missing = [p for p in (d, *d.parents) if not p.exists()]
    try:
        d.mkdir(parents=True, exist_ok=True)
        _CREATED.extend(reversed(missing))
    except OSError as exc:
        raise OutputError(f"{d}: cannot create the {what} ({describe_os_error(exc)}).") from None
    if not os.access(d, os.W_OK | os.X_OK):
        raise OutputError(f"{d}: the {what} is not writable.")
    return d


def check_output_file(path: str | Path, *, what: str = "output file") -> Path:
    """Check, before any work is done, that ``path`` can be written: its folder exists and is
    writable and ``path`` is not a folder. Raise :class:`OutputError` otherwise."""
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{p}: the {what} is an existing folder; give a file path.")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{p}: cannot write the {what} (its folder {parent} does not exist).")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{p}: cannot write the {what} (its folder {parent} is not writable).")
    return p


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit it is fsynced and renamed to ``path``.

    For writers that want a file name (``DataFrame.to_csv``, ``savefig``, ``faiss.write_index``).
    On any error the temporary file is removed and ``path`` is untouched; an ``OSError`` becomes
    an :class:`OutputError`.
    """
    dest = Path(path)
    if dest.is_dir():
        raise OutputError(f"{dest}: is a folder; cannot write a file there.")
    parent = dest.parent
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise OutputError(f"{dest}: cannot write ({describe_os_error(exc)}).") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        os.chmod(tmp, _FILE_MODE)  # mkstemp makes 0600; a finished output gets the usual umask mode
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, dest)
    except OSError as exc:
        _unlink(tmp)
        raise OutputError(f"{dest}: cannot write ({describe_os_error(exc)}).") from None
    except BaseException:
        _unlink(tmp)
        raise


@contextlib.contextmanager
def exclusive_lock(path: str | Path) -> Iterator[bool]:
    """Hold an exclusive advisory lock (``flock``) on the file ``path`` for the block, waiting for
    another process that holds it: two processes that would build the same cached artefact build it
    once, the second loads what the first wrote. Yields False (and locks nothing) where the lock file
    cannot be made, such as an unwritable cache, so a cache problem never stops the work."""
    import fcntl

    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield False
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield True
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def _unlink(p: Path) -> None:
    with contextlib.suppress(OSError):
        p.unlink()


def _write(
    path: str | Path, opener: Callable[[Path], IO[str]] | Callable[[Path], IO[bytes]], data: str | bytes
) -> Path:
    dest = Path(path)
    with atomic_path(dest) as tmp, opener(tmp) as fh:
        fh.write(data)  # type: ignore[arg-type]
        fh.flush()
    return dest


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see the module docstring)."""
    return _write(path, lambda p: open(p, "w", encoding="utf-8"), text)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return _write(path, lambda p: open(p, "wb"), data)


#: the largest user file read [bytes]: a million-sample design as CSV is about 250 MB
MAX_INPUT_BYTES = 512 * 1024 * 1024


def read_text(path: str | Path, *, what: str, error: type[E], allow_empty: bool = False) -> str:
    """The UTF-8 text of ``path``; raise ``error`` with one line naming the file when it is
    missing, unreadable, a folder, larger than MAX_INPUT_BYTES, binary (NUL bytes), not UTF-8, or
    (unless ``allow_empty``) empty."""
    p = Path(path)
    try:
        size = p.stat().st_size if p.is_file() else 0
        if size > MAX_INPUT_BYTES:
            raise error(f"{p}: {what} has {size / 2**20:,.0f} MiB; at most {MAX_INPUT_BYTES // 2**20} MiB are read.")
        raw = p.read_bytes()
    except IsADirectoryError:
        raise error(f"{p}: cannot read {what} (it is a folder).") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({describe_os_error(exc)}).") from None
    if b"\x00" in raw:
        raise error(f"{p}: {what} is a binary file; expected UTF-8 text.")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{p}: {what} is not UTF-8 text (invalid byte at offset {exc.start}).") from None
    if not allow_empty and not text.strip():
        raise error(f"{p}: {what} is empty.")
    return text


class _JSONRefusalError(ValueError):
    pass


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _JSONRefusalError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _no_constant(name: str) -> Any:
    raise _JSONRefusalError(f"{name} is not a JSON number")


def parse_json(text: str, *, source: str, error: type[E]) -> Any:
    """``json.loads(text)`` for a user's file, strict: a key given twice in one object, NaN or
    Infinity (not JSON), an integer of more than 4,300 digits, or nesting deeper than Python's
    recursion limit is one ``error`` naming the file, as is a syntax error (with its line)."""
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{source}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}).") from None
    except RecursionError:
        raise error(f"{source}: not valid JSON (nested too deeply).") from None
    except _JSONRefusalError as exc:
        raise error(f"{source}: not valid JSON ({exc}).") from None
    except ValueError as exc:  # int_max_str_digits
        raise error(f"{source}: not valid JSON ({str(exc).split(':')[0]}).") from None


def read_csv(
    text: str, *, source: str, error: type[E], delimiter: str = ","
) -> tuple[list[str], list[tuple[int, dict[str, str]]]]:
    """The header and the records (each with its line number) of a CSV text; a malformed file
    (a field over the CSV module's 131,072 characters, a NUL, an unclosed quote) is one ``error``
    naming the line."""
    reader = csv.DictReader(io.StringIO(text, newline=""), delimiter=delimiter)
    rows: list[tuple[int, dict[str, str]]] = []
    try:
        header = list(reader.fieldnames or [])
        for rec in reader:
            n = sum(v is not None for k, v in rec.items() if k is not None) + len(rec.get(None) or [])
            if None in rec or None in rec.values():  # more or fewer fields than the header names
                raise error(
                    f"{source} line {reader.line_num}: {n} field{'s' if n != 1 else ''}; "
                    f"the header names {len(header)}."
                )
            rows.append((reader.line_num, rec))
    except csv.Error as exc:  # raised before the line count moves on to the bad record
        line = reader.line_num + 1
        what = str(exc)
        if "field larger than field limit" in what:
            what = f"a field is longer than {csv.field_size_limit():,} characters"
        raise error(f"{source} line {line}: not a valid CSV ({what}).") from None
    return header, rows


_USERINFO = re.compile(r"(?P<scheme>[a-zA-Z][a-zA-Z0-9+.-]*://)(?P<user>[^/@\s:]*)(?::[^/@\s]*)?@")
_SECRET_PARAM = re.compile(r"(?i)\b(api[_-]?key|key|token|access[_-]?token|password|secret)=([^&\s\"']+)")
_BEARER = re.compile(r"(?i)\b(bearer)\s+[A-Za-z0-9._~+/=-]{6,}")
_KEYLIKE = re.compile(r"\b(sk|pk|rk)-[A-Za-z0-9_-]{8,}")


def mask_secrets(text: str) -> str:
    """``text`` with credentials masked: URL user-info, ``key=`` / ``token=`` query values, bearer
    tokens and ``sk-...``-style keys become ``***``."""
    out = _USERINFO.sub(lambda m: f"{m.group('scheme')}***@", text)
    out = _SECRET_PARAM.sub(lambda m: f"{m.group(1)}=***", out)
    out = _BEARER.sub(lambda m: f"{m.group(1)} ***", out)
    return _KEYLIKE.sub(lambda m: f"{m.group(1)}-***", out)


def mask_url(url: str) -> str:
    """``url`` safe to print: user and password replaced by ``***``, secret query values masked.
    Without a scheme (``user:secret@host:8080``) everything before the last ``@`` is user-info."""
    shown = mask_secrets(url)
    if "://" not in shown and "@" in shown:
        shown = "***@" + shown.rsplit("@", 1)[1]
    return shown


def check_url(url: str, *, what: str, error: type[E]) -> str:
    """``url`` if it is an absolute http(s) URL with a host (and a valid port); else ``error``
    with one line naming the (masked) URL and what is allowed."""
    shown = mask_url(url)
    try:
        parts = urlsplit(url)
        port = parts.port  # raises ValueError for a non-numeric or out-of-range port
        host = parts.hostname
    except ValueError as exc:
        raise error(f"{what} {shown!r} is not a valid URL ({exc}); expected http(s)://HOST[:PORT][/PATH].") from None
    if parts.scheme not in ("http", "https") or not host:
        raise error(f"{what} {shown!r} is not a valid URL; expected http(s)://HOST[:PORT][/PATH].")
    if port is not None and not (0 < port < 65536):
        raise error(f"{what} {shown!r} has port {port}; allowed: 1..65535.")
    return url


def save_figure(fig: Any, path: str | Path, *, dpi: int = 90) -> Path:
    """Write a matplotlib figure as PNG atomically, and close it (also when the write fails)."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return Path(path)
