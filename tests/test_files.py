"""Atomic writes, checked reads, masked URLs (lcpersona.files)."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from lcpersona.errors import OutputError, RagError, ScenarioError
from lcpersona.files import (
    atomic_path,
    atomic_write_text,
    check_url,
    mask_secrets,
    prepare_output_dir,
    read_text,
)


def _enospc(*_: object) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")


def test_atomic_write_replaces_whole_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    p = tmp_path / "out.json"
    p.write_text("old")
    atomic_write_text(p, "new contents")
    assert p.read_text() == "new contents"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out.json"]


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = tmp_path / "trace.csv"
    p.write_text("complete old trace\n")
    monkeypatch.setattr(os, "fsync", _enospc)
    with pytest.raises(OutputError) as info:
        atomic_write_text(p, "x" * 10_000)
    assert str(info.value) == f"{p}: cannot write (no space left on device)."
    assert p.read_text() == "complete old trace\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["trace.csv"]


def test_atomic_path_removes_the_temporary_on_any_exception(tmp_path: Path) -> None:
    p = tmp_path / "fig.png"
    with pytest.raises(KeyError), atomic_path(p) as tmp:
        tmp.write_bytes(b"half")
        raise KeyError("boom")
    assert list(tmp_path.iterdir()) == []


def test_output_dir_that_is_a_file_or_unwritable_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match=r"is an existing file, not a folder"):
        prepare_output_dir(f)
    with pytest.raises(OutputError, match=r"cannot create the output folder"):
        prepare_output_dir("/proc/lcpersona-test")
    assert prepare_output_dir(tmp_path / "a" / "b").is_dir()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"\xff\xfe\x00b\x00a\x00d", "is a binary file; expected UTF-8 text."),
        (b"caf\xe9", "is not UTF-8 text (invalid byte at offset 3)."),
        (b"  \n\n", "is empty."),
    ],
)
def test_read_text_names_what_is_wrong(tmp_path: Path, content: bytes, message: str) -> None:
    p = tmp_path / "in.yaml"
    p.write_bytes(content)
    with pytest.raises(ScenarioError) as info:
        read_text(p, what="the scenario file", error=ScenarioError)
    assert str(info.value) == f"{p}: the scenario file {message}"


def test_read_text_missing_and_folder(tmp_path: Path) -> None:
    with pytest.raises(RagError, match=r"cannot read the file \(No such file or directory\)"):
        read_text(tmp_path / "nope", what="the file", error=RagError)
    with pytest.raises(RagError, match=r"it is a folder"):
        read_text(tmp_path, what="the file", error=RagError)
    bom = tmp_path / "bom.txt"
    bom.write_bytes(b"\xef\xbb\xbfhello")
    assert read_text(bom, what="the file", error=RagError) == "hello"


def test_secrets_are_masked() -> None:
    assert mask_secrets("http://alice:s3cret@host:8080/v1") == "http://***@host:8080/v1"
    assert mask_secrets("https://host/v1?api_key=abc123&x=1") == "https://host/v1?api_key=***&x=1"
    assert mask_secrets('{"error": "bad key sk-abcdefghijklmnop"}') == '{"error": "bad key sk-***"}'
    assert mask_secrets("Authorization: Bearer abcdefghijkl") == "Authorization: Bearer ***"
    assert mask_secrets("http://127.0.0.1:8080/v1") == "http://127.0.0.1:8080/v1"


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("http://[::1", "the server URL 'http://[::1' is not a valid URL (Invalid IPv6 URL)"),
        ("ftp://host/v1", "the server URL 'ftp://host/v1' is not a valid URL"),
        ("localhost:8080", "the server URL 'localhost:8080' is not a valid URL"),
        ("http://u:pw@host:99999/v1", "the server URL 'http://***@host:99999/v1' is not a valid URL"),
    ],
)
def test_bad_urls_are_one_line_with_credentials_masked(url: str, message: str) -> None:
    with pytest.raises(RagError) as info:
        check_url(url, what="the server URL", error=RagError)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value) and "pw" not in str(info.value)
    assert check_url("http://127.0.0.1:8080/v1", what="x", error=RagError) == "http://127.0.0.1:8080/v1"
