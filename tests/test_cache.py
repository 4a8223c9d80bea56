"""The derived-artefact cache: built once even when processes ask for it at the same time."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from lcpersona.cache import cached

BUILDER = """
import sys, time
from pathlib import Path
from lcpersona.cache import cached

folder, log = Path(sys.argv[1]), Path(sys.argv[2])

def build():
    with open(log, "a") as fh:
        fh.write("built\\n")
    time.sleep(1.0)  # long enough for the other process to ask meanwhile
    return "the artefact"

value = cached(folder, "thing", ".txt", {"v": 1}, load=lambda p: p.read_text(), build=build,
               save=lambda v, p: p.write_text(v), what="test artefact")
print(value)
"""


def test_two_processes_asking_at_once_build_the_artefact_once(tmp_path: Path) -> None:
    folder, log = tmp_path / "cache", tmp_path / "builds.log"
    procs = [
        subprocess.Popen([sys.executable, "-c", BUILDER, str(folder), str(log)], stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert outs == ["the artefact\n", "the artefact\n"]
    assert log.read_text() == "built\n"  # the second process waited for the first and loaded its copy


def test_an_unwritable_cache_still_builds(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    calls: list[int] = []

    def build() -> str:
        calls.append(1)
        return "v"

    for _ in range(2):  # no lock file and no cache can be made under a file: every call builds
        assert cached(blocker / "cache", "x", ".txt", {}, load=lambda p: p.read_text(), build=build,
                      save=lambda v, p: p.write_text(v), what="test artefact") == "v"  # fmt: skip
    assert len(calls) == 2
